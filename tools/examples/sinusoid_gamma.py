"""Drive the controller's γ_s input from your own source: a sinusoid, in a diagram you build.

drake_pinch.build_diagram takes a ``gamma_source``: here a function that adds Drake's ``Sine``
(plus a constant offset, through an ``Adder``) to the builder and returns its output port, which
then feeds the controller's "gamma_s" input (and whatever else watches γ_s). The run is read back
from the loggers as a drake_pinch Result, and drake_pinch.metrics gives the relation of eq. (27):
at equilibrium φ2 - φ1 = γ_s + β_i. With a γ_s slow next to the grasp's settling time (~1 s), the
fingers' relative orientation φ2 - φ1 follows γ_s + β; the script prints the largest deviation
after a settling time and plots both.

    python tools/examples/sinusoid_gamma.py --duration 8 --amplitude-deg 20 --period 8
"""

import argparse
import json

import numpy as np

import drake_pinch as dp


def sinusoid(mean: float, amplitude: float, period: float):
    """A gamma_source for build_diagram: γ_s(t) = mean + amplitude sin(2π t / period) (rad)."""

    def add(builder):
        from pydrake.systems.primitives import Adder, ConstantVectorSource, Sine

        sine = builder.AddSystem(Sine(amplitude, 2 * np.pi / period, 0.0, 1))
        sine.set_name("gamma_sine")
        offset = builder.AddSystem(ConstantVectorSource([mean]))
        total = builder.AddSystem(Adder(2, 1))
        total.set_name("gamma_s")
        builder.Connect(sine.get_output_port(0), total.get_input_port(0))
        builder.Connect(offset.get_output_port(), total.get_input_port(1))
        return total.get_output_port()

    return add


def build(scenario, mean, amplitude, period):
    return dp.build_diagram(scenario, gamma_source=sinusoid(mean, amplitude, period))


def simulate(pd, scenario):
    """Runs the diagram; returns the Result read from its loggers."""
    simulator, context, init = dp.make_simulator(pd, scenario)
    simulator.AdvanceTo(scenario.simulation.duration)
    return dp.result_from_logs(pd, context, scenario, init)


def plot(result, series, path: str) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(result.t, np.degrees(result.gamma), "k:", label="γ_s")
    ax.plot(result.t, np.degrees(result.gamma + series.beta[:, 0]), "C1--", label="γ_s + β_1")
    ax.plot(result.t, np.degrees(series.rel), "C0", label="φ2 - φ1")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("angle (deg)")
    ax.legend()
    fig.savefig(path, dpi=120)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="paper-parallel",
                   help="a preset name or scenario YAML file (default paper-parallel)")
    p.add_argument("--backend", choices=dp.backend_names(), help="plant backend")
    p.add_argument("--duration", type=float, default=8.0, help="simulated seconds (default 8)")
    p.add_argument("--mean-deg", type=float, default=0.0, help="mean of gamma_s, degrees")
    p.add_argument("--amplitude-deg", type=float, default=20.0,
                   help="amplitude of gamma_s, degrees (default 20)")
    p.add_argument("--period", type=float, default=8.0, help="period of gamma_s, s (default 8)")
    p.add_argument("--settle", type=float, default=1.5,
                   help="ignore the first SETTLE seconds when comparing (default 1.5)")
    p.add_argument("--out", default="sinusoid_gamma.png", help="PNG to write the plot to")
    p.add_argument("--json", help="also write the comparison to this JSON file")
    args = p.parse_args()
    changes = {"simulation.duration": args.duration, "simulation.progress": False,
               # γ_s(0) = mean: start the fingers near it (V of eq. 32 needs |φ(0)| < 180°).
               "initial.relative_orientation_deg": args.mean_deg + 5.0}
    if args.backend:
        changes["simulation.backend"] = args.backend
    try:
        scenario = dp.scenario_variant(dp.load_scenario(args.scenario), changes)
    except dp.ScenarioError as e:
        p.error(str(e))
    if args.period <= 0:
        p.error("--period must be positive")
    pd = build(scenario, np.radians(args.mean_deg), np.radians(args.amplitude_deg),
               args.period)
    result = simulate(pd, scenario)
    from drake_pinch.metrics import series

    ser = series(result)
    late = result.t >= args.settle
    deviation = np.degrees(np.max(np.abs(ser.residual27[late]), axis=0))
    swing = np.degrees(np.ptp(ser.rel[late]))
    gamma_swing = np.degrees(np.ptp(result.gamma[late]))
    plot(result, ser, args.out)
    print(f"{scenario.name} on {scenario.simulation.backend}: gamma_s swings {gamma_swing:.2f} "
          f"deg, phi2 - phi1 swings {swing:.2f} deg after t = {args.settle:g} s")
    print(f"max |phi2 - phi1 - (gamma_s + beta_i)| after t = {args.settle:g} s: "
          f"{deviation[0]:.3f} deg (i = 1), {deviation[1]:.3f} deg (i = 2)")
    print(f"wrote {args.out}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"gamma_swing_deg": gamma_swing, "rel_swing_deg": swing,
                       "max_deviation_deg": deviation.tolist(), "t_end": float(result.t[-1])},
                      fh)


if __name__ == "__main__":
    main()
