#!/usr/bin/env python3
"""exoplan's perception against PCL 1.13 on the same clouds, in one run.

For each cloud, three rounds interleave PCL's harness (`pcl_bench`, voxel grid +
SACSegmentation, 15 repeats) and `exoplan profile` (100 warm runs); each round's ratio is
PCL's voxel grid + plane median over exoplan's perception median, and the median of the
three is printed with both sides' figures.

    python3 tools/pcl-ratio.py PCL_BENCH EXOPLAN CLOUD[,CONFIG] ...

PCL_BENCH is built by `../shared/tools/build-pcl-bench.sh DIR` (DIR/pcl_bench), EXOPLAN is
`target/release/exoplan`, CONFIG an optional `--config` file for that cloud.
"""

import json
import statistics
import subprocess
import sys


def main() -> None:
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    pcl_bench, exoplan, clouds = sys.argv[1], sys.argv[2], sys.argv[3:]
    for arg in clouds:
        path, _, config = arg.partition(",")
        rounds = []
        for _ in range(3):
            pcl = json.loads(
                subprocess.run(
                    [pcl_bench, path, "15", "0.025", "0.02", "3000", "-1", "-"],
                    capture_output=True, text=True, check=True,
                ).stdout
            )
            cmd = [exoplan, "profile", "--cloud", path, "--runs", "100", "--json"]
            if config:
                cmd += ["--config", config]
            prof = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
            stage = {s["stage"]: s["median_ms"] for s in prof["stages"]}
            pcl_ms = pcl["voxel_ms"]["median"] + pcl["ransac_seg_ms"]["median"]
            rounds.append((pcl_ms, stage["perception"], stage["voxel grid"], stage["pipeline"]))
        med = lambda k: statistics.median(r[k] for r in rounds)
        ratios = [r[0] / r[1] for r in rounds]
        print(
            f"{path}: {prof['points']} points; PCL voxel grid + plane {med(0):.2f} ms; exoplan "
            f"perception {med(1):.2f} ms (voxel grid {med(2):.2f}), whole pipeline {med(3):.2f} ms; "
            f"ratio per round {', '.join(f'{x:.2f}' for x in ratios)}, median {statistics.median(ratios):.2f}; "
            f"{prof['frames_cropped']} of {prof['runs']} runs cropped",
            flush=True,
        )


if __name__ == "__main__":
    main()
