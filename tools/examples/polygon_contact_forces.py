"""Simulate a pinch of your own convex polygon and plot its contact forces from the loggers.

The object is given as counter-clockwise vertices (m, in the object frame; the profile is centred
on its centroid), inline with --vertices or in a scenario YAML file (object.shape: polygon,
object.vertices). The script builds the pinch diagram with drake_pinch.build_diagram, runs it in a
Drake Simulator from the scenario's initial state, reads the "contacts" logger (the normal force
f_i and tangential force λ_i of each tip, layout drake_pinch.backends.CONTACT_FIELDS) and draws
them against time.

    python tools/examples/polygon_contact_forces.py --duration 2 --out forces.png
    python tools/examples/polygon_contact_forces.py --scenario my_object.yaml --backend rolling
"""

import argparse
import json

import drake_pinch as dp
from drake_pinch.backends import CONTACT_FIELDS, CONTACT_SIZE

# A 20 mm x 40 mm block with one chamfered corner: vertical sides where the tips press.
DEFAULT_VERTICES = "-0.01,-0.02 0.01,-0.02 0.01,0.014 0.004,0.02 -0.01,0.02"


def parse_vertices(text: str) -> list[list[float]]:
    """'x,y x,y ...' (metres) -> [[x, y], ...]."""
    try:
        return [[float(v) for v in pair.split(",")] for pair in text.split()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--vertices must be 'x,y x,y ...' in metres, got {text!r}") from None


def make_scenario(args) -> "dp.Scenario":
    if args.scenario:
        base = dp.load_scenario(args.scenario)
        changes = {}
    else:
        base = dp.load_scenario("paper-parallel")
        changes = {"object.shape": "polygon", "object.vertices": args.vertices,
                   "name": "polygon-example"}
    changes.update({"simulation.duration": args.duration, "simulation.progress": False})
    if args.backend:
        changes["simulation.backend"] = args.backend
    if args.gamma_deg is not None:
        changes.update({"controller.gamma.kind": "constant",
                        "controller.gamma.gamma_deg": args.gamma_deg})
    return dp.scenario_variant(base, changes)


def build(scenario):
    """The pinch diagram with its loggers (drake_pinch.sim.PinchDiagram)."""
    return dp.build_diagram(scenario)


def simulate(pd, scenario):
    """Runs the diagram for scenario.simulation.duration; returns (t, forces (N, 2, 2)):
    forces[k, i] = [f_i, λ_i] of tip i at time t[k]."""
    simulator, context, _ = dp.make_simulator(pd, scenario)
    simulator.AdvanceTo(scenario.simulation.duration)
    log = pd.loggers["contacts"].FindLog(context)
    contacts = log.data().T.reshape(-1, 2, CONTACT_SIZE)
    f, lam = CONTACT_FIELDS.index("f"), CONTACT_FIELDS.index("lambda")
    return log.sample_times(), contacts[:, :, [f, lam]]


def plot(t, forces, f_d: float, path: str) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.add_subplot()
    for i, style in enumerate(("-", "--")):
        ax.plot(t, forces[:, i, 0], style, color="C0", label=f"f_{i + 1} (normal)")
        ax.plot(t, forces[:, i, 1], style, color="C1", label=f"λ_{i + 1} (tangential)")
    ax.axhline(f_d, color="k", lw=0.8, ls=":", label="f_d")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("force on the object (N)")
    ax.legend(ncol=3, fontsize=8)
    fig.savefig(path, dpi=120)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--vertices", type=parse_vertices, default=parse_vertices(DEFAULT_VERTICES),
                   help="the polygon's counter-clockwise vertices, 'x,y x,y ...' in metres "
                        f"(default: {DEFAULT_VERTICES})")
    p.add_argument("--scenario", help="a scenario YAML file (or preset) instead of --vertices")
    p.add_argument("--backend", choices=dp.backend_names(), help="plant backend")
    p.add_argument("--gamma-deg", type=float, help="constant gamma_s in degrees")
    p.add_argument("--duration", type=float, default=2.0, help="simulated seconds (default 2)")
    p.add_argument("--out", default="polygon_forces.png", help="PNG to write the plot to")
    p.add_argument("--json", help="also write the final forces to this JSON file")
    args = p.parse_args()
    try:
        scenario = make_scenario(args)
    except dp.ScenarioError as e:
        p.error(str(e))
    t, forces = simulate(build(scenario), scenario)
    plot(t, forces, scenario.controller.f_d, args.out)
    final = forces[-1]
    print(f"{scenario.object.shape} on {scenario.simulation.backend}, t = {t[-1]:.3f} s: "
          f"f1 = {final[0, 0]:.4f} N, f2 = {final[1, 0]:.4f} N (f_d = "
          f"{scenario.controller.f_d:g} N), lambda1 = {final[0, 1]:+.4f} N, "
          f"lambda2 = {final[1, 1]:+.4f} N")
    print(f"wrote {args.out}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"t": float(t[-1]), "f": final[:, 0].tolist(),
                       "lambda": final[:, 1].tolist(), "f_d": scenario.controller.f_d}, fh)


if __name__ == "__main__":
    main()
