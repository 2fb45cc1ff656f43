"""Add your own LeafSystem to the pinch diagram: a push on the grasped object.

``ObjectPush`` outputs an ExternallyAppliedSpatialForce on the object's body (a force pulse of
--force N at --direction-deg in the grasp plane, from --start for --length seconds) and, for
logging, the force as a 3-vector. ``dp.simulate(scenario, extend=...)`` passes the hook to
build_diagram, which calls it before the diagram is built: it adds the push, connects it to the
plant's ``get_applied_spatial_force_input_port()`` (so this script needs a backend that is a
MultibodyPlant, ``PlantPorts.plant``, the hydroelastic one) and puts its logger in pd.loggers,
which brings the push back in ``Result.extras["push"]``. The run keeps simulate's checks: a push
that pulls the object out of the grasp ends it with status grasp_lost.

The controller regulates grip force and relative orientation only (it holds no position),
so a push moves the grasped object and the fingers together; the script prints how far, along
the push, and whether the grasp held and recovered f_d.

    python tools/examples/disturbance.py --force 0.5 --direction-deg 90 --start 1 --length 0.1
"""

import argparse
import json

import numpy as np

import drake_pinch as dp


def object_push_system(plant, body_name: str, force: np.ndarray, start: float, length: float):
    """An ObjectPush LeafSystem for `plant`'s body `body_name`, pushing with the 3-vector
    `force` (N, world frame) during [start, start + length)."""
    from pydrake.common.value import Value
    from pydrake.multibody.math import SpatialForce
    from pydrake.multibody.plant import ExternallyAppliedSpatialForce
    from pydrake.systems.framework import LeafSystem

    body = plant.GetBodyByName(body_name)

    class ObjectPush(LeafSystem):
        """A force pulse on one body's origin: outputs "spatial_forces" (for the plant's
        applied spatial force input) and "force" (3, N, for a logger)."""

        def __init__(self):
            super().__init__()
            self.DeclareAbstractOutputPort(
                "spatial_forces", lambda: Value([ExternallyAppliedSpatialForce()]),
                self._calc_spatial)
            self.DeclareVectorOutputPort("force", 3, self._calc_force)

        def _force(self, t: float) -> np.ndarray:
            on = start <= t < start + length
            return np.asarray(force, dtype=float) * (1.0 if on else 0.0)

        def _calc_spatial(self, context, output):
            push = ExternallyAppliedSpatialForce()
            push.body_index = body.index()
            push.p_BoBq_B = np.zeros(3)
            push.F_Bq_W = SpatialForce(np.zeros(3), self._force(context.get_time()))
            output.set_value([push])

        def _calc_force(self, context, output):
            output.SetFromVector(self._force(context.get_time()))

    return ObjectPush()


def extension(scenario, force: np.ndarray, start: float, length: float):
    """The `extend` hook adding an ObjectPush on the object and its logger ("push")."""
    from pydrake.systems.primitives import LogVectorOutput

    def extend(builder, pd):
        plant = pd.ports.plant
        if plant is None:
            raise ValueError(f"backend '{scenario.simulation.backend}' is not a MultibodyPlant: "
                             "it has no applied-force input for a disturbance")
        push = builder.AddSystem(object_push_system(plant, "object", force, start, length))
        push.set_name("object_push")
        builder.Connect(push.GetOutputPort("spatial_forces"),
                        plant.get_applied_spatial_force_input_port())
        # The same period as pd's own loggers (a discrete plant logs once per step).
        period = pd.backend.log_period(scenario.simulation.log_period)
        pd.loggers["push"] = LogVectorOutput(push.GetOutputPort("force"), builder, period)

    return extend


def plot(result, push, path: str) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 5), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    xy0 = result.object_state[0, :2]
    for k, name in enumerate("xy"):
        ax1.plot(result.t, 1e3 * (result.object_state[:, k] - xy0[k]),
                 label=f"object {name} - {name}(0)")
    ax1.set_ylabel("mm")
    ax1.legend()
    ax2.plot(result.t, np.linalg.norm(push, axis=1), "k", label="|push| (N)")
    ax2.plot(result.t, result.contacts[:, 0], label="f_1 (N)")
    ax2.plot(result.t, result.contacts[:, 7], "--", label="f_2 (N)")
    ax2.set_xlabel("t (s)")
    ax2.legend(ncol=3)
    fig.savefig(path, dpi=120)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="paper-parallel",
                   help="a preset name or scenario YAML file (default paper-parallel)")
    p.add_argument("--backend", choices=dp.backend_names(),
                   help="plant backend (one that is a MultibodyPlant; default the scenario's)")
    p.add_argument("--force", type=float, default=0.5, help="push magnitude, N (default 0.5)")
    p.add_argument("--direction-deg", type=float, default=90.0,
                   help="push direction in the grasp plane, degrees from +x (default 90: +y, "
                        "along the parallel faces)")
    p.add_argument("--start", type=float, default=1.0, help="push start time, s (default 1)")
    p.add_argument("--length", type=float, default=0.1, help="push duration, s (default 0.1)")
    p.add_argument("--duration", type=float, default=3.0, help="simulated seconds (default 3)")
    p.add_argument("--out", default="disturbance.png", help="PNG to write the plot to")
    p.add_argument("--json", help="also write the outcome to this JSON file")
    args = p.parse_args()
    changes = {"simulation.duration": args.duration, "simulation.progress": False}
    if args.backend:
        changes["simulation.backend"] = args.backend
    direction = np.radians(args.direction_deg)
    unit = np.array([np.cos(direction), np.sin(direction), 0.0])
    try:
        scenario = dp.scenario_variant(dp.load_scenario(args.scenario), changes)
        result = dp.simulate(scenario, extend=extension(scenario, args.force * unit,
                                                        args.start, args.length))
    except (dp.ScenarioError, ValueError) as e:
        p.error(str(e))
    push = result.extras["push"]
    t, xy = result.t, result.object_state[:, :2]
    before = xy[t < args.start][-1]
    along = (xy - before) @ unit[:2]  # displacement along the push, m
    across = (xy - before) @ np.array([-unit[1], unit[0]])
    period = dp.make_backend(scenario).log_period(scenario.simulation.log_period)
    impulse = float(np.sum(push @ unit) * period)
    f = result.contacts[:, [0, 7]]
    f_d = float(result.f_d[-1])  # the logged f_d
    after = t >= args.start
    plot(result, push, args.out)
    print(f"push {args.force:g} N at {args.direction_deg:g} deg for {args.length:g} s (logged "
          f"impulse {impulse:.4f} N s): at t = {t[-1]:.2f} s the object moved "
          f"{1e3 * along[-1]:+.3f} mm along the push, {1e3 * across[-1]:+.3f} mm across; "
          f"min f_i after the push "
          f"{np.min(f[after]):.3f} N, final f1 = {f[-1, 0]:.4f} N, f2 = {f[-1, 1]:.4f} N "
          f"(f_d = {f_d:g} N), status {result.status}")
    print(f"wrote {args.out}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"along_m": float(along[-1]), "across_m": float(across[-1]),
                       "f_end": f[-1].tolist(), "f_d": f_d, "impulse_Ns": impulse,
                       "min_f_after_push": float(np.min(f[after])),
                       "speed_end": float(np.linalg.norm(result.object_state[-1, 3:5]))}, fh)


if __name__ == "__main__":
    main()
