"""Where one request's time goes, stage by stage: the same breakdown for the ROS pipeline and in-process."""

from __future__ import annotations

from dataclasses import dataclass, fields

# Wall-clock stages, in the order a request meets them; motion_sim_s is the arm's motion in simulated seconds.
STAGES = ("arm_wait", "motion", "frame_wait", "rendering", "transport", "segmentation", "encoding", "head",
          "publication")


@dataclass
class Timings:
    """Seconds spent per stage: arm_wait is waiting for the arm to take a goal (busy with the previous
    answer's pre-grasp); frame_wait is waiting for a frame captured after a look began; transport is
    camera to segmenter to grounder; publication is building the result."""

    arm_wait: float = 0.0
    motion: float = 0.0
    motion_sim_s: float = 0.0
    frame_wait: float = 0.0
    rendering: float = 0.0
    transport: float = 0.0
    segmentation: float = 0.0
    encoding: float = 0.0
    head: float = 0.0
    publication: float = 0.0

    def plus(self, other: Timings) -> Timings:
        return Timings(**{f.name: getattr(self, f.name) + getattr(other, f.name) for f in fields(Timings)})

    def describe(self) -> str:
        """One line for people: where the time went."""
        return (f"motion {self.motion:.1f} s ({self.motion_sim_s:.1f} sim s), waiting for the arm {self.arm_wait:.2f}, "
                f"frames {self.frame_wait:.2f} + render {self.rendering:.2f} + transport {self.transport:.2f}, "
                f"segmentation {self.segmentation:.2f}, encoding {self.encoding:.2f}, head {self.head:.3f}, "
                f"publication {self.publication:.3f}")

    @property
    def compute(self) -> float:
        """Rendering, segmentation and the model: the work a request needs besides moving the arm."""
        return self.rendering + self.segmentation + self.encoding + self.head


@dataclass(frozen=True)
class LookTimes:
    """System-clock seconds of one look's events, from the call to the grounder's receipt of the view."""

    called: float
    captured: float
    published: float
    received_all: float
    segmented: float
    delivered: float

    def add_to(self, timings: Timings) -> None:
        """Split the look's wall time (call to delivery) into waiting for a fresh frame, rendering, transport
        and segmentation; what happened before the call (a frame captured as the arm stopped) is not counted."""
        captured = max(self.called, self.captured)
        published = max(captured, self.published)
        received_all = max(published, self.received_all)
        segmented = max(received_all, self.segmented)
        delivered = max(segmented, self.delivered)
        timings.frame_wait += captured - self.called
        timings.rendering += published - captured
        timings.transport += received_all - published + delivered - segmented
        timings.segmentation += segmented - received_all
