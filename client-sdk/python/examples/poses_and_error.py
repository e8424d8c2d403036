#!/usr/bin/python3
"""Print a tool's poses from a running kerfd and plot its error over time.

    poses_and_error.py --tool drill [--domain 0] [--seconds 10]
                       [--gt gt_poses.tum] [--plot error.png] [--tum live.tum]

Prints one line per pose (state, position in mm, tags, latency). With --gt
(a TUM file of ground-truth T_beam_camera, e.g. from `kerf synth`), each pose
is compared with the ground truth nearest in time: position error (mm) and
rotation error (deg) over time, plotted with matplotlib to --plot. Without
--gt the plot shows the position's 1-sigma from the pose covariance. --tum
writes what was received (8-column TUM + a .frames.csv sidecar), which
`kerf eval poses` and kerf.eval_poses() evaluate like any trajectory.
"""
import argparse
import math
import sys

import numpy as np

import kerf


def rotation_deg(Ra, Rb):
    c = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tool", default="drill")
    parser.add_argument("--domain", type=int, default=-1)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--gt", help="ground-truth TUM (T_beam_camera)")
    parser.add_argument("--gt-time-offset", type=float, default=None,
                        help="seconds added to ground-truth stamps (default: align the first pose "
                             "to the ground truth's start when the clocks differ by > 1 h)")
    parser.add_argument("--plot", help="write the error plot (PNG)")
    parser.add_argument("--tum", help="write the received poses as TUM")
    parser.add_argument("--quiet", action="store_true", help="no line per pose")
    args = parser.parse_args()

    gt = kerf.read_tum(args.gt) if args.gt else None
    times, errors_mm, errors_deg, sigmas_mm, received = [], [], [], [], []
    with kerf.Client(domain_id=args.domain) as client:
        if not client.wait_for_server(10.0):
            print("no kerfd on the DDS domain", file=sys.stderr)
            return 1
        offset = args.gt_time_offset
        for pose in client.poses(args.tool, timeout=2.0):
            if not args.quiet:
                p = 1000.0 * pose.position
                print(f"{pose.tool_id} {pose.state:12s} t={pose.exposure_time:.3f} "
                      f"p=({p[0]:8.2f}, {p[1]:8.2f}, {p[2]:8.2f}) mm tags={pose.markers_used} "
                      f"latency={1000 * pose.latency:.1f} ms")
            if pose.ok:
                received.append(pose)
                times.append(pose.exposure_time)
                sigmas_mm.append(1000.0 * math.sqrt(max(0.0, pose.covariance[:3, :3].trace())))
                if gt is not None:
                    if offset is None:
                        gap = pose.exposure_time - gt["timestamps"][0]
                        offset = gap if abs(gap) > 3600 else 0.0
                    i = int(np.argmin(np.abs(gt["timestamps"] + offset - pose.exposure_time)))
                    T = gt["T"][i]
                    errors_mm.append(1000.0 * np.linalg.norm(pose.position - T[:3, 3]))
                    errors_deg.append(rotation_deg(pose.T_beam_camera[:3, :3], T[:3, :3]))
            if times and times[-1] - times[0] >= args.seconds:
                break
    if not received:
        print(f"no OK pose of {args.tool} received", file=sys.stderr)
        return 1
    t = np.array(times) - times[0]
    if errors_mm:
        print(f"{len(received)} poses: position error mean {np.mean(errors_mm):.3f} mm "
              f"(max {np.max(errors_mm):.3f}), rotation error mean {np.mean(errors_deg):.4f} deg")
    else:
        print(f"{len(received)} poses: position sigma mean {np.mean(sigmas_mm):.3f} mm")
    if args.tum:
        kerf.write_tum(args.tum, np.array(times), np.array([p.T_beam_camera for p in received]),
                       extras={"markers_used": [str(p.markers_used) for p in received]},
                       header=[f"kerf poses_and_error.py: {args.tool}"])
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(8, 3.5))
        if errors_mm:
            ax.plot(t, errors_mm, label="position error (mm)")
            ax2 = ax.twinx()
            ax2.plot(t, errors_deg, color="tab:orange", label="rotation error (deg)")
            ax2.set_ylabel("deg")
            ax.set_title(f"{args.tool}: error against {args.gt}")
        else:
            ax.plot(t, sigmas_mm, label="position 1-sigma (mm)")
            ax.set_title(f"{args.tool}: position uncertainty from the pose covariance")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("mm")
        ax.legend(loc="upper left")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=100)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
