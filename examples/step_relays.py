"""Step ``relays-cooperative`` from Python, collect what you need per step, plot it.

A notebook-style script (each block is a cell): open the scenario, step it one bus step at
a time, read every vehicle's ground-truth position and, from the RF graph, the connectivity
index c of (3.24) and how many sensors reach the base station after each step, and draw
the x-y paths and both link figures over sim time into a PNG.
Run ``python step_relays.py`` (the whole 38 s mission, 30 s to a minute of wall time) or
``python step_relays.py --until 12`` for the takeoff, the deployment and the first 4 s of
learning.
"""

import argparse

import matplotlib

matplotlib.use("Agg")  # no display needed
import matplotlib.pyplot as plt
import numpy as np

import skyground

RELAYS = ("relays-0", "relays-1", "relays-2")
SENSORS = ("sensors-0", "sensors-1", "sensors-2", "sensors-3")
LEARNING_S = 8.0  # takeoff 0-4 s, deployment 4-8 s, then the relays learn (docs/relays.md)

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--until", type=float, default=None, help="sim time to stop at, s (default: the end)")
parser.add_argument("--seed", type=int, default=0)
parser.add_argument("--out", default="runs/step-relays", help="run folder (new or empty)")
parser.add_argument("--figure", default="relays.png", help="the PNG to write")
args = parser.parse_args()

# %% step the run, one bus step at a time, and keep what we want to plot
times_s, positions, connectivity, reaching_base = [], [], [], []
with skyground.open("relays-cooperative", seed=args.seed, out=args.out) as sim:
    end_s = sim.scenario.duration_s if args.until is None else args.until
    sim.step()  # step 0's graph is computed before any pose is known (every radio alone): skip it
    while sim.t_s < end_s and sim.step():
        times_s.append(sim.t_s)
        positions.append([sim.state(body).position[:2] for body in RELAYS + SENSORS])
        graph = sim.latest("net/graph")  # GraphReport: C (3.22), rank of L (3.23), components
        connectivity.append(graph.index)  # c = rank(L) / (N - 1)
        component = dict(zip(graph.nodes, graph.labels))
        reaching_base.append(sum(component[s] == component["base"] for s in SENSORS))
positions = np.array(positions)  # (steps, bodies, 2)
connectivity, reaching_base = np.array(connectivity), np.array(reaching_base)

# %% plot: x-y paths (start o, end x), c and the sensors reaching the base over sim time
fig = plt.figure(figsize=(12, 5), layout="constrained")
paths, links = fig.add_subplot(1, 2, 1), fig.add_subplot(2, 2, 2)
reach = fig.add_subplot(2, 2, 4, sharex=links)
for k, body in enumerate(RELAYS + SENSORS):
    line, = paths.plot(positions[:, k, 0], positions[:, k, 1], "-" if body in RELAYS else "--", label=body)
    paths.plot(*positions[0, k], "o", color=line.get_color())
    paths.plot(*positions[-1, k], "x", color=line.get_color())
paths.set(xlabel="x (m)", ylabel="y (m)", aspect="equal", title="(a) paths, start o, end x")
paths.legend(fontsize="small", loc="best")
links.plot(times_s, connectivity, color="black", label="c (3.24), RF graph")
links.axvline(LEARNING_S, color="tab:red", linestyle=":", label="learning starts (Algorithm 3.2)")
links.set(ylabel="c", ylim=(-0.05, 1.05), title="(b) relative connectivity index")
links.legend(loc="lower left", fontsize="small")
reach.step(times_s, reaching_base, where="post", color="tab:blue", label="sensors in the base's component")
reach.axvline(LEARNING_S, color="tab:red", linestyle=":", label="learning starts (Algorithm 3.2)")
reach.set(xlabel="sim time (s)", ylabel="sensors", ylim=(-0.2, len(SENSORS) + 0.2), yticks=range(len(SENSORS) + 1),
          title="(c) sensors connected to the base")
reach.legend(loc="lower left", fontsize="small")
fig.savefig(args.figure, dpi=120)

# %% what the run says
learning = np.array(times_s) >= LEARNING_S
print(f"{len(times_s)} steps to {times_s[-1]:g} s; c mean {connectivity.mean():.4f}, min {connectivity.min():.4f}")
if learning.any():
    print(f"while learning: c mean {connectivity[learning].mean():.4f}, min {connectivity[learning].min():.4f}; "
          f"sensors connected to the base mean {reaching_base[learning].mean():.2f}, "
          f"worst {reaching_base[learning].min()}")
for k, body in enumerate(RELAYS):
    print(f"{body}: from ({positions[0, k, 0]:.3f}, {positions[0, k, 1]:.3f}) "
          f"to ({positions[-1, k, 0]:.3f}, {positions[-1, k, 1]:.3f}) m")
print(f"figure {args.figure}; run folder {sim.out_dir}")
