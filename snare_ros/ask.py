"""Ask the running pipeline from a shell (the ros2 command line is not on PyPI): load a scene, send
expressions one at a time (the /snare/ground action) and print each answer as a JSON line, with the
ground-truth object nearest to the choice when a scene was loaded. The last line counts every answer
seen on /snare/referent, so a duplicate shows.

    python -m snare_ros.ask --scene config/scenes/two_blocks.json "the red box" "the blue can"
"""

from __future__ import annotations

import argparse
import json
import time

import rclpy

from snare_ros.probe import PipelineClient, nearest_object


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Ask the running pipeline for referents; one JSON line each.")
    parser.add_argument("expressions", nargs="+")
    parser.add_argument("--scene", help="scene file to put on the table first (the sim's scene_file)")
    parser.add_argument("--timeout", type=float, default=120.0, help="longest wait for the pipeline and per answer, s")
    parser.add_argument("--linger", type=float, default=1.0, help="seconds to keep listening for extra answers")
    args = parser.parse_args(argv)
    rclpy.init()
    client = PipelineClient("ask")
    try:
        client.wait_ready(args.timeout)
        truth = client.load_scene(args.scene) if args.scene else {}
        for text in args.expressions:
            start = time.monotonic()
            (result,) = client.ask(text, timeout=args.timeout)
            print(json.dumps({
                "request_id": result.request_id, "expression": result.expression, "status": result.status,
                "message": result.message, "chosen": nearest_object(truth, result.chosen_position) if truth else None,
                "wall_s": round(time.monotonic() - start, 4), "total_time": round(result.total_time, 4),
                "num_views": result.num_views}), flush=True)
        end = time.monotonic() + args.linger
        client.spin_until(lambda: time.monotonic() > end, args.linger + 1, "extra answers")
        print(json.dumps({"answers": len(client.results),
                          "request_ids": [r.request_id for r in client.results]}), flush=True)
    finally:
        client.close()
        rclpy.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
