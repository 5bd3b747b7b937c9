"""Tabletop segmentation without ROS: table plane, instances, crops, world boxes and stable ids."""

from .segmenter import Detection, Segmenter, SegmenterConfig, ViewSegmentation
from .tracking import ObjectTracker

__all__ = ["Detection", "Segmenter", "SegmenterConfig", "ViewSegmentation", "ObjectTracker"]
