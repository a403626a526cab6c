"""Calibrate on real ETH pedestrians, plan with CP-SIPP among their predictions, plot.

    pip install matplotlib            # besides cpnav and numpy
    python examples/python/eth_cp_sipp.py [--out eth_cp_sipp.png] [--frame 10250]

1. Calibration. The shipped Seq2Seq LSTM that never saw ETH (trained on the other four
   scenes) predicts every pedestrian 12 steps (4.8 s) ahead; each frame's score is the
   largest error over its pedestrians, per horizon. Frames before 9000 calibrate; the later
   ones check that the 90% quantiles cover about 90% of new frames.
2. The scene. At one later frame, every pedestrian with 8 observed positions is predicted
   12 steps ahead with the same model.
3. The plan. The plaza becomes a grid of 0.4 m cells, so one cell per 0.4 s step is 1 m/s
   (1.4 m/s diagonally); the predictions and the scores go to cell units. CP-SIPP finds the
   fastest path whose every step is at one of the confidence levels, choosing the highest
   level at which a path exists ("auto"). Beyond 12 steps a prediction holds its last
   position and the 12-step score is used (the scenario format's rule).
4. The check. Along the plan, the distance to where the pedestrians really went.
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import cpnav  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
TRACKS = REPO / "datasets" / "eth-ucy" / "biwi_eth.txt"
CELL = 0.4  # metres per grid cell
FRAME_STEP = 10  # frame ids per 0.4 s step
PERSON = 0.3  # pedestrian radius, metres
LEVELS = (0.95, 0.9, 0.8, 0.7, 0.6, 0.5)
HALF = 5.0  # half the side of the square planned in, metres
MISCOVERAGE = 0.1


def calibrate():
    cal = cpnav.calibrate(TRACKS, "lstm")  # plain "lstm" on ETH: the model trained without ETH
    early = cal["frames"] < 9000
    scores, test = cal["scores"][early], cal["scores"][~early]
    coverage = cpnav.coverage(scores, test, MISCOVERAGE)
    print(f"calibration: {len(scores)} frames before 9000, {len(test)} later frames to test")
    print("  90% radius q_h (m), h = 1, 6, 12:", np.round(coverage["quantiles"][[0, 5, 11]], 2))
    print("  coverage on the later frames    :", np.round(coverage["coverage"][[0, 5, 11]], 3))
    return scores, coverage


def scene(frame):
    """Observed histories (n, 8, 2), their predictions (n, 12, 2) and the truth (n, 12, 2),
    nan where a pedestrian has left."""
    rows = np.loadtxt(TRACKS)
    where = {(int(f), int(p)): (x, y) for f, p, x, y in rows}
    peds = sorted(int(p) for f, p, _, _ in rows if f == frame)
    history, truth = [], []
    for p in peds:
        obs = [where.get((frame - FRAME_STEP * k, p)) for k in range(7, -1, -1)]
        if None in obs:
            continue
        history.append(obs)
        truth.append([where.get((frame + FRAME_STEP * h, p), (np.nan, np.nan))
                      for h in range(1, 13)])
    history = np.array(history)
    predicted = cpnav.Predictor("lstm", scene="eth").predict(history, horizon=12)
    return history, predicted, np.array(truth)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("eth_cp_sipp.png"))
    parser.add_argument("--frame", type=int, default=10250)
    args = parser.parse_args()

    scores, coverage = calibrate()
    history, predicted, truth = scene(args.frame)
    print(f"frame {args.frame}: {len(history)} pedestrians predicted 4.8 s ahead")

    # the grid: a square of 2 * HALF metres around the pedestrians (origin at its lower left
    # corner); the robot crosses it from the middle of the bottom edge to the top
    centre = np.round(history[:, -1].mean(axis=0))
    lo, hi = centre - HALF, centre + HALF
    width = height = int(round(2 * HALF / CELL)) + 1
    to_cells = lambda p: (np.asarray(p) - lo) / CELL  # noqa: E731
    paths = [np.vstack([to_cells(h[-1]), to_cells(p)]) for h, p in zip(history, predicted)]
    start = (width // 2, 0)
    goal = (width // 2, height - 1)
    scenario = cpnav.Scenario(
        np.ones((height, width), bool), start, goal, horizon=4 * (width + height),
        scores=scores / CELL, obstacles=paths, obstacle_radius=PERSON / CELL,
        confidence_levels=LEVELS, min_confidence="auto",
    )
    out = cpnav.plan_arrays(scenario, "cp-sipp")
    if out["status"] != "found":
        raise SystemExit(f"no plan at any level {LEVELS}")
    k = out["arrival_time"]
    print(f"CP-SIPP: {width} x {height} cells; every step at confidence >= "
          f"{out['min_confidence']} (the highest feasible level), arrival after {k} steps "
          f"({0.4 * k:.1f} s)")
    print(f"  lowest per-step confidence {out['lowest_confidence']:.3f}, union bound on any "
          f"violation over the first 12 steps "
          f"{cpnav.union_bound(out['confidence'][1:13]):.3f}")

    # where the pedestrians really went, along the first 12 steps of the plan
    robot = lo + CELL * out["path"]
    steps = range(1, min(k, 12) + 1)
    gaps = [np.nanmin(np.linalg.norm(truth[:, t - 1] - robot[t], axis=1)) - PERSON
            for t in steps if not np.isnan(truth[:, t - 1]).all()]
    print(f"  smallest true clearance in those steps: {min(gaps):.2f} m")

    fig, (ax_q, ax_map, ax_c) = plt.subplots(
        1, 3, figsize=(16, 5.2), gridspec_kw={"width_ratios": [1, 1.6, 1]}
    )
    h = np.arange(1, 13)
    ax_q.plot(h, coverage["quantiles"], "o-", color="tab:red", label="90% radius $q_h$")
    ax_q.set_xlabel("horizon h (0.4 s steps)")
    ax_q.set_ylabel("radius (m)")
    ax_q2 = ax_q.twinx()
    ax_q2.plot(h, coverage["coverage"], "s--", color="tab:gray", label="coverage, later frames")
    ax_q2.axhline(1 - MISCOVERAGE, color="tab:gray", lw=0.8)
    ax_q2.set_ylim(0.5, 1.02)
    ax_q2.set_ylabel("coverage")
    ax_q.set_title("1. calibration: LSTM on ETH (held out)")
    lines = ax_q.get_legend_handles_labels()[0] + ax_q2.get_legend_handles_labels()[0]
    ax_q.legend(lines, [ln.get_label() for ln in lines], loc="upper left", fontsize=8)

    q = coverage["quantiles"]
    for i, (hist, pred) in enumerate(zip(history, predicted)):
        ax_map.plot(hist[:, 0], hist[:, 1], color="0.55", lw=1)
        ax_map.plot(pred[:, 0], pred[:, 1], ".", color="tab:red", ms=3)
        ax_map.plot(truth[i, :, 0], truth[i, :, 1], color="tab:green", lw=0.8, alpha=0.7)
        for t in (3, 6):
            ax_map.add_patch(plt.Circle(pred[t - 1], PERSON + q[t - 1], color="tab:red",
                                        alpha=0.06))
        ax_map.add_patch(plt.Circle(hist[-1], PERSON, color="k"))
    sc = ax_map.scatter(robot[:, 0], robot[:, 1], c=np.arange(k + 1), cmap="viridis", s=14,
                        zorder=3)
    ax_map.plot(*robot[0], "b^", ms=9)
    ax_map.plot(*robot[-1], "b*", ms=12)
    fig.colorbar(sc, ax=ax_map, label="t (0.4 s steps)", fraction=0.04)
    ax_map.set_aspect("equal")
    ax_map.set_xlim(lo[0], hi[0])
    ax_map.set_ylim(lo[1], hi[1])
    ax_map.set_xlabel("x (m)")
    ax_map.set_ylabel("y (m)")
    ax_map.set_title(f"2. ETH frame {args.frame}: pedestrians at t = 0 (black), observed "
                     f"(grey),\nLSTM predictions (red; 90% regions at t = 3, 6), truth (green)",
                     fontsize=9)

    t = np.arange(k + 1)
    ax_c.step(t[1:], out["confidence"][1:], where="mid", label="c(s_t, t)")
    ax_c.step(t[1:], out["level"][1:], where="mid", ls="--", label="level")
    ax_c.axhline(out["min_confidence"], color="tab:red", lw=0.8, label="c_min (auto)")
    ax_c.set_ylim(0, 1.02)
    ax_c.set_xlabel("t (0.4 s steps)")
    ax_c.set_ylabel("confidence")
    bound12 = cpnav.union_bound(out["confidence"][1:13])
    ax_c.set_title(f"3. CP-SIPP: {k} steps at level >= {out['min_confidence']}\n"
                   f"union bound, first 12 steps: {bound12:.2f}", fontsize=10)
    ax_c.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
