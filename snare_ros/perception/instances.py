"""Splitting what stands on the table into instances: cut at depth jumps and colour changes, then group
the colour regions of one object by 3D shape.

Two touching objects come apart where the depth jumps between them (one in front of the other)
or where their chromaticity differs; two touching objects of one colour at one depth stay one.
A colour region that does not reach down to the table (a lid, a band, a lamp shade) cannot
stand there alone: it joins the regions it touches without a depth jump, and the object that
stands under or around it; a thin one (a handle, a spout) joins what it touches in 3D even where
the body hides the joint. A leg joins what it touches and what stands over its top. A region
mostly surrounded by one other without a depth jump (a label, a stripe) is a patch on it, and one
seen through another's opening within its footprint is its inside."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from snare_ros.parameters import described

# The four neighbour offsets (dy, dx) used to compare a pixel with its neighbours.
NEIGHBOURS = ((0, 1), (1, 0), (0, -1), (-1, 0))
# Added to r + g + b before normalising so that near-black pixels do not make noisy chromaticity.
DARK_DAMPING = 10.0
# Every how many pixels (in x and y) the 3D gaps between regions are measured.
GAP_STRIDE = 2
# A sphere fit with a larger radius is a nearly flat patch, not a ball.
MAX_BALL_RADIUS_M = 0.15


@dataclass(frozen=True)
class SplitConfig:
    depth_jump_m: float = described(0.01, "A depth step above this (plus depth_jump_ratio * depth) separates objects",
                                    0.0, 1.0)
    depth_jump_ratio: float = described(0.02, "Depth-proportional part of the depth step that separates objects",
                                        0.0, 1.0)
    chroma_jump: float = described(0.06, "A chromaticity (r, g, b over r + g + b) step above this separates objects "
                                   "(1.0: never)", 0.0, 1.0)
    # A region is unsupported (part of another object) when its lowest point is higher above the table
    # than support_m and than support_ratio times its highest (a sphere's hidden underside is not that).
    support_m: float = described(0.01, "A colour region whose lowest point is higher above the table (and higher "
                                 "than support_ratio of its top) is part of the object it touches", 0.0, 1.0)
    support_ratio: float = described(0.35, "See support_m", 0.0, 1.0)
    min_contact_px: int = described(5, "Neighbour pixel pairs without a depth jump that join such a region to the "
                                    "region it touches", 1, 1_000_000)
    min_support_overlap: float = described(0.5, "Share of such a region's footprint over another region that joins "
                                           "them (the region stands on it)", 0.0, 1.0)
    hold_reach_m: float = 0.05  # a raised region narrower than hold_max_width_m is held by the nearest region
    hold_max_width_m: float = 0.02  # this close in 3D (a handle)
    pole_width_m: float = 0.015  # a region on the table narrower than this is a leg or post of what it touches
    pole_reach_m: float = 0.02  # in 3D (or attach_m horizontally from what stands over its top, hidden under a seat)
    attach_m: float = described(0.01, "A thin colour region off the table this close in 3D to another region is "
                                "attached to it, even seen behind it (a handle whose joint the body hides)", 0.0, 1.0)
    behind_share: float = 0.2  # of its border hidden behind another region: a raised region seen behind it stays apart
    ball_fit_ratio: float = 0.1  # sphere fit residual (share of the radius) of a ball, which stands though raised
    flat_part_m: float = 0.02  # a region on the table lower than this is a part of what it touches (a blade)
    # A region on top of another is an object of its own (stacked) when both are this tall, its narrowest
    # width is this share of its height (no slab: a screen, a chair's back), the other's top face (within
    # ledge_m of its top) shows around it on this share of its pixel count, and it stands over the other
    # (min_support_overlap) covering less than lid_overlap of the larger footprint (a lid covers its jar).
    stack_min_height_m: float = 0.025
    stack_min_width_ratio: float = 0.5
    ledge_m: float = 0.003
    stack_ledge_share: float = 0.2
    lid_overlap: float = 0.75
    enclosed_share: float = described(0.5, "A colour region with this share of its border touching one other region "
                                      "without a depth jump is a patch on it (a label, a stripe)", 0.0, 1.0)
    min_pixels: int = described(80, "Smaller instances are dropped as specks", 1, 1_000_000, name="min_object_pixels")


def chromaticity(rgb: np.ndarray) -> np.ndarray:
    """Brightness-invariant colour: shading changes r, g and b together, so box faces look alike."""
    rgb = rgb.astype(np.float32)
    return rgb / (rgb.sum(axis=-1, keepdims=True) + DARK_DAMPING)


def _span(length: int, step: int) -> slice:
    return slice(max(0, step), length + min(0, step))


def _shifted(array: np.ndarray, dy: int, dx: int, fill) -> np.ndarray:
    """array moved so that out[y, x] = array[y + dy, x + dx]; fill where that falls outside."""
    out = np.full_like(array, fill)
    h, w = array.shape[:2]
    out[_span(h, -dy), _span(w, -dx)] = array[_span(h, dy), _span(w, dx)]
    return out


def _jump(config: SplitConfig, depth: np.ndarray) -> np.ndarray:
    """The smallest depth step away from a pixel at depth that separates objects."""
    return config.depth_jump_m + config.depth_jump_ratio * depth


def _cut_pixels(candidate: np.ndarray, depth: np.ndarray, chroma: np.ndarray, config: SplitConfig) -> np.ndarray:
    """Pixels on the far side of a depth jump, or after a colour change, to a candidate neighbour."""
    cut = np.zeros_like(candidate)
    threshold = _jump(config, depth)
    for dy, dx in NEIGHBOURS[:2]:
        other_on = _shifted(candidate, dy, dx, False)
        other_depth = _shifted(depth, dy, dx, np.nan)
        other_chroma = _shifted(chroma, dy, dx, 0.0)
        both = candidate & other_on
        with np.errstate(invalid="ignore"):
            farther = both & (depth - other_depth > threshold)
            nearer = both & (other_depth - depth > threshold)
        colour = both & (np.abs(chroma - other_chroma).max(axis=-1) > config.chroma_jump)
        cut |= farther | colour
        cut |= _shifted(nearer, -dy, -dx, False)
    return cut


def _reattach(labels: np.ndarray, loose: np.ndarray, depth: np.ndarray, chroma: np.ndarray,
              config: SplitConfig) -> np.ndarray:
    """Give each loose (cut) pixel the label of its most alike labelled neighbour, growing inwards.

    Only neighbours without a depth jump qualify, so a sliver seen behind an edge stays apart.
    """
    labels = labels.copy()
    height, width = labels.shape
    for _ in range(8):
        ys, xs = np.nonzero(loose & (labels == 0))
        if len(ys) == 0:
            break
        best_cost = np.full(len(ys), np.inf, np.float32)
        best_label = np.zeros(len(ys), labels.dtype)
        for dy, dx in NEIGHBOURS:
            ny, nx = np.clip(ys + dy, 0, height - 1), np.clip(xs + dx, 0, width - 1)
            other = labels[ny, nx]
            step = np.abs(depth[ys, xs] - depth[ny, nx])
            cost = step * 10.0 + np.abs(chroma[ys, xs] - chroma[ny, nx]).sum(axis=-1)
            with np.errstate(invalid="ignore"):
                smooth = step <= _jump(config, depth[ys, xs])
            better = (other > 0) & smooth & (cost < best_cost)
            best_cost[better] = cost[better]
            best_label[better] = other[better]
        if not best_label.any():
            break
        labels[ys, xs] = np.where(best_label > 0, best_label, labels[ys, xs])
    return labels


@dataclass(frozen=True)
class Contact:
    """Neighbour pixel pairs between two regions (without a depth jump, or one hiding the other), and how low
    they reach on each side."""

    pairs: int
    lowest_first: float  # lowest height above the table of the first region's pixels in the contact
    lowest_second: float


def _smooth_contacts(labels: np.ndarray, depth: np.ndarray, height: np.ndarray,
                     config: SplitConfig) -> dict[tuple[int, int], Contact]:
    """The contacts between each two labels a < b."""
    firsts, seconds, first_heights, second_heights = [], [], [], []
    for dy, dx in NEIGHBOURS[:2]:
        other, other_depth = _shifted(labels, dy, dx, 0), _shifted(depth, dy, dx, np.nan)
        other_height = _shifted(height, dy, dx, np.nan)
        with np.errstate(invalid="ignore"):
            smooth = np.abs(depth - other_depth) <= _jump(config, depth)
        pair = smooth & (labels > 0) & (other > 0) & (labels != other)
        mine_first = labels[pair] < other[pair]
        firsts.append(np.minimum(labels[pair], other[pair]))
        seconds.append(np.maximum(labels[pair], other[pair]))
        first_heights.append(np.where(mine_first, height[pair], other_height[pair]))
        second_heights.append(np.where(mine_first, other_height[pair], height[pair]))
    return _contacts(firsts, seconds, first_heights, second_heights)


def _occlusions(labels: np.ndarray, depth: np.ndarray, height: np.ndarray,
                config: SplitConfig) -> dict[tuple[int, int], Contact]:
    """Neighbour pixel pairs where one label hides another across a depth jump, keyed (front, back)."""
    fronts, backs, front_heights, back_heights = [], [], [], []
    for dy, dx in NEIGHBOURS:
        other, other_depth = _shifted(labels, dy, dx, 0), _shifted(depth, dy, dx, np.nan)
        with np.errstate(invalid="ignore"):
            behind = (labels > 0) & (other > 0) & (labels != other) & (depth - other_depth > _jump(config, depth))
        fronts.append(other[behind])
        backs.append(labels[behind])
        front_heights.append(_shifted(height, dy, dx, np.nan)[behind])
        back_heights.append(height[behind])
    return _contacts(fronts, backs, front_heights, back_heights)


def _contacts(firsts: list[np.ndarray], seconds: list[np.ndarray], first_heights: list[np.ndarray],
              second_heights: list[np.ndarray]) -> dict[tuple[int, int], Contact]:
    """Pixel pairs (first label, second label, their heights) grouped by the two labels."""
    first, second = np.concatenate(firsts).astype(np.int64), np.concatenate(seconds).astype(np.int64)
    if len(first) == 0:
        return {}
    base = int(max(first.max(), second.max())) + 1
    codes = first * base + second
    order = np.argsort(codes, kind="stable")
    found, starts, counts = np.unique(codes[order], return_index=True, return_counts=True)
    first_low = np.minimum.reduceat(np.nan_to_num(np.concatenate(first_heights)[order], nan=np.inf), starts)
    second_low = np.minimum.reduceat(np.nan_to_num(np.concatenate(second_heights)[order], nan=np.inf), starts)
    return {(int(c // base), int(c % base)): Contact(int(n), float(f), float(s))
            for c, n, f, s in zip(found, counts, first_low, second_low, strict=True)}


def _extremes(values: np.ndarray, labels: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Smallest and largest finite value under each label 0..count-1 (inf and -inf where none)."""
    kept = (labels > 0) & np.isfinite(values)
    lowest, highest = np.full(count, np.inf), np.full(count, -np.inf)
    if kept.any():
        index = np.arange(1, count)
        low, high, _, _ = ndimage.extrema(values[kept], labels[kept], index)
        present = np.isin(index, labels[kept])
        lowest[1:][present], highest[1:][present] = np.asarray(low)[present], np.asarray(high)[present]
    return lowest, highest


def _footprints(labels: np.ndarray, count: int, points: np.ndarray) -> np.ndarray:
    """count x 4 world-frame (x0, y0, x1, y1) box of each label's points."""
    (x0, x1), (y0, y1) = _extremes(points[..., 0], labels, count), _extremes(points[..., 1], labels, count)
    return np.stack([x0, y0, x1, y1], axis=1)


def _overlap(first: np.ndarray, second: np.ndarray, which=min) -> float:
    """Intersection of two (x0, y0, x1, y1) boxes as a share of the smaller (which=max: the larger) box."""
    width = min(first[2], second[2]) - max(first[0], second[0])
    depth = min(first[3], second[3]) - max(first[1], second[1])
    area = which((b[2] - b[0]) * (b[3] - b[1]) for b in (first, second))
    return float(max(width, 0) * max(depth, 0) / area) if area > 0 else 0.0


def _border_lengths(labels: np.ndarray, count: int) -> np.ndarray:
    """Neighbour pixel pairs of each label with any other label (background included)."""
    lengths = np.zeros(count, np.int64)
    for dy, dx in NEIGHBOURS:
        differs = labels != _shifted(labels, dy, dx, 0)
        lengths += np.bincount(labels[differs], minlength=count)
    return lengths


class NearestRegion:
    """Which regions lie near a given one in 3D, or over it. Points are thinned to every GAP_STRIDE-th
    pixel each way: plenty to find a handle's attachment or a leg's seat."""

    def __init__(self, labels: np.ndarray, points: np.ndarray, height: np.ndarray) -> None:
        grid = (slice(None, None, GAP_STRIDE),) * 2
        thin_labels, thin_points, thin_height = labels[grid], points[grid], height[grid]
        kept = (thin_labels > 0) & np.isfinite(thin_points).all(axis=-1) & np.isfinite(thin_height)
        self.owner, self.where, self.height = thin_labels[kept], thin_points[kept], thin_height[kept]

    def _distances(self, mine: np.ndarray, able: np.ndarray, reach: float,
                   dims: slice = slice(None)) -> tuple[np.ndarray, np.ndarray]:
        """Owners of the able points and their distances to the nearest of mine (inf beyond reach)."""
        if not mine.any() or not able.any():
            return np.zeros(0, self.owner.dtype), np.zeros(0)
        distance, _ = cKDTree(self.where[mine][:, dims]).query(self.where[able][:, dims], distance_upper_bound=reach)
        return self.owner[able], distance

    def __call__(self, region: int, eligible: np.ndarray, reach: float) -> int | None:
        """The eligible label (a boolean per label) nearest to region within reach, or None."""
        owners, distance = self._distances(self.owner == region, eligible[self.owner] & (self.owner != region), reach)
        return int(owners[np.argmin(distance)]) if np.isfinite(distance).any() else None

    def attached(self, region: int, eligible: np.ndarray, reach: float) -> set[int]:
        """The eligible labels with points within reach of region's in 3D."""
        owners, distance = self._distances(self.owner == region, eligible[self.owner] & (self.owner != region), reach)
        return {int(label) for label in np.unique(owners[np.isfinite(distance)])}

    def over(self, region: int, eligible: np.ndarray, reach: float) -> set[int]:
        """The eligible labels with points higher than region's top and within reach of it horizontally:
        what a leg holds up, its own top hidden under it."""
        mine = self.owner == region
        if not mine.any():
            return set()
        top = self.height[mine].max()
        owners, distance = self._distances(mine & (self.height >= top - reach),
                                           eligible[self.owner] & (self.owner != region) & (self.height > top),
                                           reach, slice(0, 2))
        return {int(label) for label in np.unique(owners[np.isfinite(distance)])}


def _is_ball(points: np.ndarray, config: SplitConfig) -> bool:
    """Whether Nx3 (x, y, height) points lie on a sphere resting on the table: a ball shows no bottom."""
    if len(points) < 10:
        return False
    design = np.column_stack([2 * points, np.ones(len(points))])
    solution = np.linalg.lstsq(design, (points ** 2).sum(axis=1), rcond=None)[0]
    centre = solution[:3]
    radius = float(np.sqrt(max(solution[3] + centre @ centre, 0.0)))
    residual = np.sqrt(np.mean((np.linalg.norm(points - centre, axis=1) - radius) ** 2))
    return bool(radius <= MAX_BALL_RADIUS_M and residual <= config.ball_fit_ratio * radius
                and abs(centre[2] - radius) <= config.ball_fit_ratio * radius + config.support_m)


def _finite(rows: np.ndarray) -> np.ndarray:
    return rows[np.isfinite(rows).all(axis=1)]


def _narrow_widths(labels: np.ndarray, count: int, points: np.ndarray) -> np.ndarray:
    """Each label's width in the world's horizontal plane across its narrowest direction (a slab's thickness)."""
    widths = np.zeros(count)
    for label in range(1, count):
        xy = _finite(points[labels == label][:, :2])
        if len(xy) >= 3:
            widths[label] = 2 * np.sqrt(3 * max(np.linalg.eigvalsh(np.cov(xy.T))[0], 0.0))
    return widths


class _Grouping:
    """The colour regions of one view, what is known of each, and which object each belongs to so far."""

    def __init__(self, labels: np.ndarray, count: int, depth: np.ndarray, height: np.ndarray,
                 points: np.ndarray, config: SplitConfig) -> None:
        self.labels, self.count, self.depth, self.height, self.config = labels, count, depth, height, config
        self.lowest, self.highest = _extremes(height, labels, count)
        self.unsupported = (self.lowest > config.support_m) \
            & (self.lowest > config.support_ratio * np.maximum(self.highest, 0.0))
        self.unsupported[0] = False
        self.flat = ~self.unsupported & (self.highest < config.flat_part_m)
        self.flat[0] = False
        self.boxes = _footprints(labels, count, points)
        self.widths = _narrow_widths(labels, count, points)
        self.sizes = np.bincount(labels.ravel(), minlength=count)
        with np.errstate(invalid="ignore"):
            self.ledges = np.bincount(labels[height >= self.highest[labels] - config.ledge_m], minlength=count)
        self.border = _border_lengths(labels, count)
        self.solid = self.sizes >= config.min_pixels
        self.solid[0] = False
        self.occluded = _occlusions(labels, depth, height, config)
        self.nearest = NearestRegion(labels, points, height)
        grid = (slice(None, None, GAP_STRIDE),) * 2
        self.thin_labels, self.shape = labels[grid], np.dstack([points[grid][..., :2], height[grid]])
        self.parent = list(range(count))

    def root(self, label: int) -> int:
        parent = self.parent
        while parent[label] != label:
            parent[label] = parent[parent[label]]
            label = parent[label]
        return label

    def join(self, first: int, second: int) -> None:
        self.parent[self.root(first)] = self.root(second)

    def stacked(self, top: int, base: int) -> bool:
        """Whether top is a block of its own standing on base's top face, which shows around it."""
        cfg, lowest, highest, boxes = self.config, self.lowest, self.highest, self.boxes
        tall = highest[top] - highest[base]  # how far it rises above base, its sides seen or not
        return bool(min(tall, highest[base] - lowest[base]) >= cfg.stack_min_height_m
                    and self.widths[top] >= cfg.stack_min_width_ratio * tall
                    and lowest[top] >= highest[base] - cfg.support_m
                    and self.ledges[base] >= cfg.stack_ledge_share * self.sizes[top]
                    and _overlap(boxes[top], boxes[base]) >= cfg.min_support_overlap
                    and _overlap(boxes[top], boxes[base], max) < cfg.lid_overlap)

    def hold(self, part: int, holder: int) -> None:
        if not self.stacked(part, holder):
            self.join(part, holder)

    def hidden_by(self, front: int, back: int) -> int:
        """Neighbour pixel pairs where front hides back."""
        hidden = self.occluded.get((front, back))
        return 0 if hidden is None else hidden.pairs

    def join_touching(self) -> None:
        """Patches join what surrounds them, flat parts what they touch, raised regions what they rest on."""
        cfg, border, flat, unsupported, lowest = self.config, self.border, self.flat, self.unsupported, self.lowest
        for (a, b), contact in _smooth_contacts(self.labels, self.depth, self.height, cfg).items():
            touching = contact.pairs >= cfg.min_contact_px
            if contact.pairs >= cfg.enclosed_share * min(border[a], border[b]) or (touching and (flat[a] or flat[b])):
                self.join(a, b)
            elif touching and unsupported[a] and contact.lowest_first <= lowest[a] + cfg.support_m:
                self.hold(a, b)
            elif touching and unsupported[b] and contact.lowest_second <= lowest[b] + cfg.support_m:
                self.hold(b, a)

    def join_insides(self) -> None:
        """A region seen through an opening of another, within its footprint, is its inside (a vase's neck)."""
        boxes = self.boxes
        area = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
        for (front, back), hidden in self.occluded.items():
            if hidden.pairs >= self.config.enclosed_share * self.border[back] and area[back] <= area[front] \
                    and _overlap(boxes[back], boxes[front]) >= self.config.min_support_overlap:
                self.join(back, front)

    def join_hanging(self, region: int) -> None:
        """A thin raised region (a handle, a spout, a screen) that is not a ball joins what it touches in 3D,
        seen behind it or not, and hangs from the nearest lower region unless that hides its rest."""
        cfg, lowest, highest = self.config, self.lowest, self.highest
        if self.widths[region] >= cfg.hold_max_width_m or highest[region] - lowest[region] <= cfg.ledge_m \
                or _is_ball(_finite(self.shape[self.thin_labels == region]), cfg):
            return
        for other in self.nearest.attached(region, self.solid, cfg.attach_m):
            self.hold(region, other)
        holder = self.nearest(region, self.solid & (lowest < lowest[region]), cfg.hold_reach_m)
        if holder is not None and self.hidden_by(holder, region) < cfg.behind_share * self.border[region]:
            self.hold(region, holder)

    def join_pole(self, region: int) -> None:
        """A leg or post joins what it touches in 3D and what stands over its top."""
        cfg = self.config
        touched = self.nearest(region, self.solid, cfg.pole_reach_m)
        box = self.boxes[region]
        foot = ((box[0] + box[2]) / 2, (box[1] + box[3]) / 2)
        margin = cfg.attach_m
        over = {other for other in self.nearest.over(region, self.solid, cfg.pole_reach_m)
                if self.boxes[other][0] - margin <= foot[0] <= self.boxes[other][2] + margin
                and self.boxes[other][1] - margin <= foot[1] <= self.boxes[other][3] + margin}
        for holder in over | ({touched} - {None}):
            self.join(region, holder)

    def join_raised_and_poles(self) -> None:
        cfg = self.config
        for region in range(1, self.count):
            if self.lowest[region] > cfg.support_m:
                self.join_hanging(region)
            elif self.widths[region] < cfg.pole_width_m and self.highest[region] >= cfg.flat_part_m:
                self.join_pole(region)

    def join_supported(self) -> None:
        """An unsupported region stands over a part of the object whose footprint it overlaps, or within it;
        a flat region that such an object hides and whose footprint overlaps it is its base (a stand's foot)."""
        groups: dict[int, list[int]] = {}
        for label in range(1, self.count):
            groups.setdefault(self.root(label), []).append(label)
        boxes, cfg = self.boxes, self.config
        for region in np.flatnonzero(self.unsupported | self.flat):
            for members in groups.values():
                group_box = np.concatenate([boxes[members, :2].min(axis=0), boxes[members, 2:].max(axis=0)])
                if region in members or _overlap(boxes[region], group_box) < cfg.min_support_overlap:
                    continue
                if self.unsupported[region]:
                    self.hold(region, max(members, key=lambda m: _overlap(boxes[region], boxes[m])))
                elif sum(self.hidden_by(m, region) for m in members) >= cfg.min_contact_px:
                    self.join(region, members[0])

    def relabelled(self) -> np.ndarray:
        return np.array([self.root(label) for label in range(self.count)], np.int32)[self.labels]


def _join_parts(labels: np.ndarray, count: int, depth: np.ndarray, height: np.ndarray,
                points: np.ndarray, config: SplitConfig) -> np.ndarray:
    """Relabel so that the colour regions of one object share a label.

    A region not reaching the table is held by what it touches at its bottom without a depth jump,
    by the object under or around its footprint, or, when thin, by what it touches in 3D or the region
    nearest in 3D (a handle seen across a depth jump) unless it is a ball or the top of an object seen
    behind that region. A flat region on the table (a blade, a hammer's head) is part of what it
    touches without a depth jump; a region mostly surrounded by one other is a patch on it, and one
    seen through another's opening is its inside. A leg joins what it touches and what stands over
    its top. Two regions that both stand on the table stay apart, and so does a block standing on
    another with its own footprint (stacked): there colour separates touching objects.
    """
    grouping = _Grouping(labels, count, depth, height, points, config)
    grouping.join_touching()
    grouping.join_insides()
    grouping.join_raised_and_poles()
    grouping.join_supported()
    return grouping.relabelled()


def split_instances(candidate: np.ndarray, depth: np.ndarray, rgb: np.ndarray, points: np.ndarray,
                    height: np.ndarray, config: SplitConfig) -> list[np.ndarray]:
    """Boolean masks (full image size) of the instances among candidate pixels, largest first; specks dropped.

    points are the pixels' world points and height their heights above the table.
    """
    ys, xs = np.nonzero(candidate)
    if len(ys) == 0:
        return []
    roi = (slice(ys.min(), ys.max() + 1), slice(xs.min(), xs.max() + 1))
    local, depth, chroma = candidate[roi], depth[roi], chromaticity(rgb[roi])
    cut = _cut_pixels(local, depth, chroma, config)
    count, labels = cv2.connectedComponents((local & ~cut).astype(np.uint8), connectivity=4)
    labels = _reattach(labels.astype(np.int32), local & cut, depth, chroma, config)
    labels = _join_parts(labels, count, depth, height[roi], points[roi], config)
    sizes = np.bincount(labels.ravel(), minlength=count)
    masks = []
    for label in np.argsort(-sizes):
        if label > 0 and sizes[label] >= config.min_pixels:
            mask = np.zeros_like(candidate)
            mask[roi] = labels == label
            masks.append(mask)
    return masks
