"""The grounder's request handling without ROS: ids, lost-message counting, view checks, what answers say."""

import math

import pytest

from snare_ros.referent import cut_note, known_words
from snare_ros.requests import REQUESTS_PER_MS, SequenceGaps, request_ids, vantage_table_problems, view_problems


def test_request_ids_count_up_and_a_restart_starts_above_every_earlier_id():
    first = request_ids(1_765_000_000_123_456_789)
    ids = [next(first) for _ in range(5)]
    assert ids == list(range(ids[0], ids[0] + 5)) and ids[0] == 1_765_000_000_123 * REQUESTS_PER_MS
    restarted = request_ids(1_765_000_000_124_000_000)  # one millisecond later
    assert next(restarted) > ids[-1] and next(restarted) < 2**64


def test_sequence_gaps_count_what_one_publisher_lost():
    gaps = SequenceGaps()
    assert [gaps.missed(n) for n in (1, 2, 3, 10, 11, 30)] == [0, 0, 0, 6, 0, 18]
    assert gaps.missed(None) == 0


def test_sequence_gaps_follow_several_publishers_and_late_joiners():
    gaps = SequenceGaps()
    interleaved = [1, 1, 2, 2, 3, 1, 4, 3, 2]  # three publishers, no loss
    assert sum(gaps.missed(n) for n in interleaved) == 0
    late = SequenceGaps()
    assert late.missed(57) == 0 and late.missed(58) == 0  # a publisher older than this subscriber
    assert late.missed(60) == 1


def test_sequence_gaps_keep_a_bounded_number_of_runs():
    gaps = SequenceGaps(max_runs=4)
    for _ in range(10):
        gaps.missed(1)
    assert len(gaps.runs) == 4


@pytest.mark.parametrize("ids,centroids,crops,problem", [
    ([1, 2], [(0, 0, 0), (1, 1, 1)], [None, None], None),
    ([0, 2], [(0, 0, 0), (1, 1, 1)], [None, None], "id 0"),
    ([3, 3], [(0, 0, 0), (1, 1, 1)], [None, None], "[3] appear more than once"),
    ([1, 2], [(0, math.nan, 0), (1, 1, math.inf)], [None, None], "[1, 2] have a centroid that is not finite"),
    ([1, 2], [(0, 0, 0), (1, 1, 1)], [None, "the crop is bgra8"], "[2] have a crop that cannot be read (the crop is"),
])
def test_views_with_unusable_objects_are_refused(ids, centroids, crops, problem):
    problems = view_problems(ids, centroids, crops)
    assert (problems == []) if problem is None else any(problem in p for p in problems)


def image(encoding: str, width: int, height: int, step: int, size: int):
    from sensor_msgs.msg import Image

    return Image(encoding=encoding, width=width, height=height, step=step, data=bytes(size))


@pytest.mark.parametrize("crop,problem", [
    (image("rgb8", 4, 3, 12, 36), None),
    (image("bgra8", 4, 3, 16, 48), "the crop is bgra8 4x3; a non-empty rgb8 image is needed"),
    (image("mono8", 4, 3, 4, 12), "the crop is mono8"),
    (image("", 0, 0, 0, 0), "the crop is unencoded 0x0"),
    (image("rgb8", 0, 5, 0, 0), "the crop is rgb8 0x5"),
    (image("rgb8", 4, 3, 63, 36), "rgb8 image 4x3 has step 63 and 36 bytes; expected step 12"),
    (image("rgb8", 4, 3, 12, 35), "has step 12 and 35 bytes"),
])
def test_a_crop_the_model_cannot_read_is_named_with_why(crop, problem):
    from snare_ros.ros_io import crop_problem

    assert crop_problem(crop) == problem if problem is None else problem in crop_problem(crop)


@pytest.mark.parametrize("names,azimuths,problem", [
    (["initial", "left_high"], [0.0, 40.0], None),
    ([], [], "it names no vantage point"),
    (["initial", " "], [0.0, 40.0], "an empty name"),
    (["left", "left"], [0.0, 40.0], "names ['left'] appear more than once"),
    (["left", "right"], [math.nan, math.inf], "vantage points ['left', 'right'] have an azimuth that is not finite"),
])
def test_a_vantage_table_the_grounder_cannot_use_is_refused(names, azimuths, problem):
    problems = vantage_table_problems(names, azimuths)
    assert (problems == []) if problem is None else any(problem in p for p in problems)


def test_a_cut_is_said_only_when_there_was_one():
    assert cut_note("the red box", 1000) is None
    assert cut_note("mug " * 500, 1000) == "the expression was cut to its first 1000 of 1999 characters"


@pytest.fixture(scope="module")
def tokenizer():
    from snare_ros.models import load_grounding_model

    return load_grounding_model().tokenizer


@pytest.mark.parametrize("text,words", [
    ("the red box", ["the", "red", "box"]),
    ("the 🍺 mug", ["the", "mug"]),
    ("42", []),
    ("42 17 3.5", []),
    ("红色的盒子", []),
    ("красная коробка", []),
    ("xqzv bnrt", []),
])
def test_known_words_are_whole_words_of_the_encoders_vocabulary(tokenizer, text, words):
    assert known_words(text, tokenizer) == words
