#!/usr/bin/python3
"""Parameter study: the gap the thesis's vertical cut opens, as a function of Poisson's ratio.

The scene is scenes/thesis_vertical_cut.json (thesis 5.1.2, figure 5-2): a 9x9x9 cube,
prestretched by 10 % between its clamped x faces, is cut through along its mid-plane by a
scripted scalpel between t = 0 and 1.3, and each piece then relaxes towards its own clamp.
For each nu the script builds the scene from its dict with material.poisson_ratio changed,
runs the cut step by step with the module (the loop of `sphcut run`) and records the gap:
the mean over the 81 particle pairs facing each other across the cut (lattice columns 4
and 5) of (x5 - x4) - dx, i.e. how far the two material faces of the cut have moved apart
(0.1 dx = 0.025 at t = 0, from the prestretch). After the cut the pieces swing about their
rest shape with a period of about 6 time units, decaying slowly, so the settled gap is the
mean over the last --window time units (default 12, about two periods), with the smallest
and largest gap in that window as its bar. Were each piece to relax to its clamp's
displacement uniformly (the -x piece to d = 0, the +x piece to d = 0.225), the gap would be
the prestretch of the whole cube, 0.1 * 2.25 = 0.225 = 0.9 dx; gravity's sag and the
pieces' Poisson contraction at the clamps change it. It writes a plot of the gap over time
for each nu and of the settled gap against nu, and prints a table.

Each run takes the scene's 3000 steps (t = 30), by when the pieces' swing after the cut has
died down (Kelvin-Voigt damping, T = 0.2); six runs take about half a minute on 2 cores.
--steps shortens them (the test runs 150). Usage:

    PYTHONPATH=build/python /usr/bin/python3 examples/python/poisson_gap_study.py \
        -o docs/images/poisson_gap_study.png
"""
import argparse
import pathlib
import sys

import numpy as np

import sphcut

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[2]


def gap_pairs(model):
    """Particle indices (a, b): a in lattice column 4 (on the cut plane, the -x piece's face),
    b in column 5 (the +x piece's face), for every (j, k)."""
    nx, ny, nz = model.body.counts
    mid = nx // 2
    a = [model.index_of(mid, j, k) for j in range(ny) for k in range(nz)]
    b = [model.index_of(mid + 1, j, k) for j in range(ny) for k in range(nz)]
    return np.array(a), np.array(b)


def cut_and_relax(scene, steps, record_every):
    """Runs the scene's cut as `sphcut run` does; returns times and gaps every record_every
    steps."""
    model = sphcut.Model(scene)
    state = sphcut.initial_state(model, scene)
    session = sphcut.CuttingSession(model, scene.cutting.settings)
    path = scene.cutting.path
    a, b = gap_pairs(model)
    x = model.reference_positions  # read-only view
    d = state.displacement  # writable view, updated in place by every step
    dx = model.spacing

    def gap():
        return float(np.mean((x[b, 0] + d[b, 0]) - (x[a, 0] + d[a, 0])) - dx)

    times, gaps = [state.time], [gap()]
    finished = False
    for n in range(1, steps + 1):
        sphcut.step(model, state, scene.dt, scene.integrator)
        if not finished:
            session.move_to(model, state, sphcut.pose_at(path, state.time))
            if state.time >= path.end_time:
                finished = True
                session.finish(model, state)
        if n % record_every == 0:
            times.append(state.time)
            gaps.append(gap())
    if sphcut.first_non_finite(model, state) is not None:
        raise RuntimeError(f"nu = {scene.material.poisson_ratio}: the run blew up")
    return np.array(times), np.array(gaps), model.count(sphcut.ParticleKind.HYBRID)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scene", type=pathlib.Path,
                        default=SOURCE_DIR / "scenes" / "thesis_vertical_cut.json")
    parser.add_argument("--nu", type=float, nargs="+", default=[0.0, 0.1, 0.2, 0.3, 0.4, 0.45],
                        help="Poisson ratios to run")
    parser.add_argument("--steps", type=int, default=None,
                        help="steps per run (default: the scene's, 3000)")
    parser.add_argument("--record-every", type=int, default=10)
    parser.add_argument("--window", type=float, default=12.0,
                        help="time window at the end over which the gap is averaged")
    parser.add_argument("-o", "--output", type=pathlib.Path, default=pathlib.Path("poisson_gap_study.png"))
    args = parser.parse_args(argv)

    base = sphcut.load_scene(args.scene).to_dict()
    results = []
    print(f"{'nu':>6} {'dt limit':>9} {'hybrids':>8} {'gap':>8} {'gap / dx':>9} {'min':>8} {'max':>8}")
    for nu in args.nu:
        spec = dict(base)
        spec["material"] = dict(base["material"], poisson_ratio=nu)
        scene = sphcut.Scene.from_dict(spec)
        limit = sphcut.describe(scene).stability.dt_limit(scene.integrator.kind)
        if scene.dt > limit:
            raise SystemExit(f"nu = {nu}: dt = {scene.dt} is above the stable limit {limit:.4g}")
        steps = scene.steps if args.steps is None else args.steps
        times, gaps, hybrids = cut_and_relax(scene, steps, args.record_every)
        dx = scene.body.spacing
        window = gaps[times >= times[-1] - args.window]
        settled = (float(np.mean(window)), float(window.min()), float(window.max()))
        results.append((nu, times, gaps, settled))
        print(f"{nu:6.2f} {limit:9.4f} {hybrids:8d} {settled[0]:8.5f} {settled[0] / dx:9.4f} "
              f"{settled[1]:8.5f} {settled[2]:8.5f}")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    cmap = plt.get_cmap("viridis")
    for i, (nu, times, gaps, _) in enumerate(results):
        left.plot(times, gaps, color=cmap(i / max(len(results) - 1, 1)), label=f"ν = {nu:g}")
    left.axvspan(0, base["cutting"]["path"][-1]["time"], color="0.9", label="scalpel moving")
    end = results[0][1][-1]
    left.axvspan(max(end - args.window, 0), end, color="0.95", label="averaging window")
    prestretch = 0.1 * base["body"]["particles"][0] * base["body"]["spacing"]
    left.set_xlabel("time t")
    left.set_ylabel("gap across the cut (x5 − x4 − Δx)")
    left.set_title("Opening of the vertical cut")
    left.legend(fontsize=8)
    nus = np.array([r[0] for r in results])
    mean = np.array([r[3][0] for r in results])
    low = mean - np.array([r[3][1] for r in results])
    high = np.array([r[3][2] for r in results]) - mean
    right.errorbar(nus, mean, yerr=[low, high], fmt="o-", color="tab:red", capsize=3,
                   label=f"mean over t ≥ {max(end - args.window, 0):g} (bars: min, max)")
    for axis in (left, right):
        axis.axhline(prestretch, color="0.4", ls="--", lw=1,
                     label="each piece at its clamp's displacement")
    right.set_xlabel("Poisson's ratio ν")
    right.set_ylabel("settled gap")
    right.set_title("Gap after the cut against ν")
    right.legend(fontsize=8)
    fig.suptitle("thesis_vertical_cut: 9×9×9 cube, 10 % prestretch, E = 0.7, T = 0.2, g = 0.1")
    args.output.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.output, dpi=110)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
