"""The words SimSNARE's expressions use: category nouns, part names, shape phrases, colour words."""

from __future__ import annotations

from snare_ros.sim.objects import COLOR_SYNONYMS

NOUNS: dict[str, tuple[str, ...]] = {
    "mug": ("mug", "coffee mug", "cup"), "cup": ("cup", "teacup"), "teapot": ("teapot", "tea pot"),
    "kettle": ("kettle", "tea kettle"), "pitcher": ("pitcher", "jug"), "watering_can": ("watering can",),
    "jar": ("jar", "container"), "vase": ("vase",), "bowl": ("bowl", "dish"), "bucket": ("bucket", "pail"),
    "pot": ("pot", "cooking pot"), "can": ("can", "tin"), "bottle": ("bottle",),
    "trash_can": ("trash can", "garbage can", "bin", "trash bin", "wastebasket"),
    "flowerpot": ("flower pot", "planter", "pot"), "chair": ("chair",), "armchair": ("armchair", "chair"),
    "stool": ("stool",), "bench": ("bench",), "table": ("table",), "desk": ("desk", "table"),
    "side_table": ("side table", "end table", "table"), "cabinet": ("cabinet", "cupboard"),
    "drawer_unit": ("dresser", "chest of drawers", "drawer unit"), "nightstand": ("nightstand", "bedside table"),
    "bookshelf": ("bookshelf", "shelf", "bookcase"), "box": ("box", "crate"), "chest": ("chest", "trunk"),
    "suitcase": ("suitcase", "luggage"), "speaker": ("speaker", "speaker box"),
    "monitor": ("monitor", "screen", "display"), "radio": ("radio", "stereo"),
    "computer_tower": ("computer", "computer tower", "pc"), "microwave": ("microwave", "microwave oven"),
    "toaster": ("toaster",), "lamp": ("lamp", "desk lamp", "light"), "hammer": ("hammer",),
    "spatula": ("spatula", "turner"), "pan": ("pan", "frying pan", "skillet"),
}
GENERIC_NOUNS = ("one", "object", "thing")

# role -> (singular forms, plural forms, can be felt blindfolded)
PARTS: dict[str, tuple[tuple[str, ...], tuple[str, ...], bool]] = {
    "handle": (("handle",), ("handles",), True), "lid": (("lid", "cover"), ("lids",), True),
    "knob": (("knob",), ("knobs",), True), "spout": (("spout", "nozzle"), ("spouts",), True),
    "label": (("label", "sticker", "logo"), ("labels",), False), "stripe": (("stripe", "band"), ("stripes",), False),
    "pedal": (("pedal", "foot pedal"), ("pedals",), True), "saucer": (("saucer", "plate"), ("saucers",), True),
    "leg": (("leg",), ("legs",), True), "cushion": (("cushion", "pad"), ("cushions",), True),
    "shelf": (("shelf",), ("shelves",), True), "drawer": (("drawer",), ("drawers",), True),
    "back": (("back", "backrest"), ("backs",), True), "slat": (("slat", "bar"), ("slats", "bars"), True),
    "back_panel": (("panel on the back", "back panel"), ("back panels",), False),
    "arm": (("armrest", "arm"), ("armrests", "arms"), True), "wheel": (("wheel",), ("wheels",), True),
    "stand": (("stand",), ("stands",), True), "base": (("base",), ("bases",), True),
    "door": (("door",), ("doors",), True), "cone": (("speaker cone", "speaker"), ("speakers", "circles"), True),
    "screen": (("screen", "display"), ("screens",), False), "dial": (("dial",), ("dials",), True),
    "grille": (("grille", "grill"), ("grilles",), False), "button": (("button",), ("buttons",), True),
    "antenna": (("antenna",), ("antennas",), True), "slot": (("slot",), ("slots",), True),
    "lever": (("lever",), ("levers",), True), "latch": (("latch", "clasp", "lock"), ("latches",), True),
    "shade": (("shade", "lampshade"), ("shades",), True), "head": (("head",), ("heads",), True),
    "claw": (("claw",), ("claws",), True), "blade": (("blade",), ("blades",), True),
}
COUNTABLE = ("handle", "leg", "drawer", "door", "shelf", "knob", "wheel", "cone", "dial", "button", "slot", "slat")
NUMBER_WORDS = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")

# Shape words are adjectives ("round mug") unless listed here with the phrase that carries them.
SHAPE_PHRASES: dict[str, str] = {
    "narrow at the top": "narrow at the top", "wide at the top": "wide at the top", "on wheels": "on wheels",
    "arched handle": "with an arched handle", "thick legs": "with thick legs", "thin legs": "with thin legs",
    "tall back": "with a tall back", "low back": "with a low back", "open front": "with an open front",
    "curved top": "with a curved top", "flat top": "with a flat top", "square base": "with a square base",
    "round base": "with a round base",
    "bent arm": "with a bent arm", "cone shaped shade": "with a cone shaped shade",
    "cylindrical shade": "with a cylindrical shade", "dome shade": "with a dome shade",
    "tall stand": "with a tall stand", "short stand": "with a short stand", "big head": "with a big head",
    "small head": "with a small head", "wide blade": "with a wide blade", "narrow blade": "with a narrow blade",
    "thick handle": "with a thick handle",
}
# (dimension, direction) -> comparative words. The views are scaled to fill the crop, as SNARE's
# renders are, so comparisons are of proportions: "taller" is taller for its width.
COMPARATIVES: dict[tuple[str, int], tuple[str, ...]] = {
    ("height", 1): ("taller", "slimmer"), ("height", -1): ("shorter", "squatter", "lower"),
    ("width", 1): ("wider", "broader"), ("width", -1): ("narrower", "thinner"),
}
# Shape words the views measure: (quantity, sign); the quantity is the silhouette's height/width
# ratio ("proportion") or a part role's share of its object's pixels; sign -1 means less of it.
SHAPE_MEASURES: dict[str, tuple[str, int]] = {
    "tall": ("proportion", 1), "narrow": ("proportion", 1), "short": ("proportion", -1),
    "squat": ("proportion", -1), "low": ("proportion", -1), "flat": ("proportion", -1), "wide": ("proportion", -1),
    "shallow": ("proportion", -1), "deep": ("proportion", 1),
    "thick legs": ("leg", 1), "thin legs": ("leg", -1), "wide blade": ("blade", 1), "narrow blade": ("blade", -1),
    "big head": ("head", 1), "small head": ("head", -1), "tall back": ("back", 1), "low back": ("back", -1),
    "tall stand": ("stand", 1), "short stand": ("stand", -1), "thick handle": ("handle", 1),
}
# Words the views show to contradict a shape word (the recipe gives an object one word of each pair).
# Shape words in neither table ("long": the views do not measure a footprint's length) are never claimed.
OPPOSITE_PAIRS = (
    ("tall", "short"), ("tall", "squat"), ("tall", "low"), ("shallow", "deep"), ("thick legs", "thin legs"),
    ("wide blade", "narrow blade"), ("big head", "small head"), ("tall back", "low back"),
    ("tall stand", "short stand"), ("square base", "round base"), ("round", "square"), ("round", "boxy"),
    ("round", "rectangular"), ("circular", "square"), ("circular", "rectangular"), ("cylindrical", "tapered"),
    ("cylindrical", "flared"), ("tapered", "flared"), ("narrow at the top", "wide at the top"),
    ("cone shaped shade", "cylindrical shade"), ("cone shaped shade", "dome shade"),
    ("cylindrical shade", "dome shade"), ("thin", "thick"), ("curved top", "flat top"),
    ("straight", "curved"), ("straight", "bulging"), ("straight", "tapered"), ("straight", "flared"),
)
SHAPE_OPPOSITES: dict[str, frozenset[str]] = {
    word: frozenset(b if a == word else a for a, b in OPPOSITE_PAIRS if word in (a, b))
    for pair in OPPOSITE_PAIRS for word in pair
}
PART_COMPARATIVES: dict[int, tuple[str, ...]] = {1: ("bigger", "larger", "longer"), -1: ("smaller", "shorter")}

COLOR_WORDS = frozenset(w for words in COLOR_SYNONYMS.values() for w in words)
SHAPE_WORDS = frozenset(
    "round circular square boxy rectangular cylindrical straight tapered flared bulging tall short squat long "
    "low narrow wide flat thin thick shallow deep curved arched bent cone dome shaped taller higher shorter "
    "lower wider bigger larger narrower smaller thinner longer skinny rectangle cylinder slimmer squatter "
    "broader".split())
