"""The default backend: a discrete (SAP) MultibodyPlant with compliant-hydroelastic tips.

The plant's settings are ``simulation.plant`` (Drake's MultibodyPlantConfig). The fingers come
from ``models/fingers/finger.sdf`` (welded at x = 0 and x = d), the object from
``models/objects/<shape>.sdf`` on a PlanarJoint, gravity off (assumption v). The controller's
damping term -k_v q̇ is integrated implicitly by the plant: every joint actuator is PD-controlled
with kp = 0, kd = k_v and a zero desired velocity, so SAP applies -k_v q̇ at the end of each step
(an explicit -k_v q̇ at a 1 ms step is unstable on these light links, docs/design.md).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.geometry import HydroelasticContactRepresentation
from pydrake.multibody.plant import AddMultibodyPlant, ContactResults
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from ..profiles import profile_for
from . import CONTACT_SIZE, Backend, PlantPorts
from .drawing import load_pinch_models


class StateSplitter(LeafSystem):
    """Plant state → finger_state [q1, q2, v1, v2] (12) and object_state [x, y, θ, ẋ, ẏ, θ̇]."""

    def __init__(self, plant, finger_instances, planar_joint):
        super().__init__()
        nq = plant.num_positions()
        joints = [plant.GetJointByName(f"joint{j}", m) for m in finger_instances
                  for j in (1, 2, 3)]
        qi = np.array([j.position_start() for j in joints])
        vi = np.array([j.velocity_start() for j in joints])
        self._finger_idx = np.concatenate([qi, nq + vi]).astype(int)
        p0, v0 = planar_joint.position_start(), planar_joint.velocity_start()
        self._object_idx = np.array([p0, p0 + 1, p0 + 2, nq + v0, nq + v0 + 1, nq + v0 + 2])
        self._x = self.DeclareVectorInputPort("plant_state", plant.num_multibody_states())
        self.DeclareVectorOutputPort("finger_state", 12, self._calc_finger)
        self.DeclareVectorOutputPort("object_state", 6, self._calc_object)

    def _calc_finger(self, context, out):
        out.SetFromVector(self._x.Eval(context)[self._finger_idx])

    def _calc_object(self, context, out):
        out.SetFromVector(self._x.Eval(context)[self._object_idx])


class ContactReporter(LeafSystem):
    """ContactResults → one contact sample per tip (layout: backends.CONTACT_FIELDS).

    f_i, λ_i are the components of the hydroelastic force on the object along the inward normal
    n_i and t_i = R(90°) n_i; c_i is the contact surface's centroid; n_i is the object's inward
    normal at the boundary point nearest to the tip centre (from the exact profile, not the
    faceted collision mesh); Δx_i = r - (signed distance from the tip centre to the profile).
    A tip out of contact reports f = λ = 0, c = NaN and Δx < 0 (minus the gap).
    """

    def __init__(self, plant, tip_geometries, object_geometry, tip_bodies, object_body,
                 profile, radius, tip_offset):
        super().__init__()
        self._tips = list(tip_geometries)
        self._obj = object_geometry
        self._tip_bodies = list(tip_bodies)
        self._object_body = object_body
        self._query = profile.fast()  # the plain-float Profile.query (profiles.py)
        self._tip_index = [int(b.index()) for b in tip_bodies]
        self._object_index = int(object_body.index())
        self._r = radius
        self._offset = tip_offset
        self._results = self.DeclareAbstractInputPort(
            "contact_results", plant.get_contact_results_output_port().Allocate())
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate())
        self.DeclareVectorOutputPort("contacts", 2 * CONTACT_SIZE, self._calc)
        # Δx_i alone (no ContactResults): what a per-step grasp-loss check needs, ~10 µs.
        self.DeclareVectorOutputPort("gaps", 2, self._calc_gaps,
                                     prerequisites_of_calc={self._poses.ticket()})

    def _geometry(self, context):
        """Per tip (n_x, n_y, Δx) in the world, from the body poses and the exact profile."""
        poses = self._poses.Eval(context)
        X_WO = poses[self._object_index]
        o, R_WO = X_WO.translation(), X_WO.rotation().matrix()
        c, s = R_WO[0, 0], R_WO[1, 0]  # the object turns about z only (PlanarJoint)
        out = []
        for index in self._tip_index:
            X_WT = poses[index]
            t, R = X_WT.translation(), X_WT.rotation().matrix()
            # Tip centre p_LT = (0, offset, 0) in link 3, then into the object frame.
            px = t[0] + R[0, 1] * self._offset - o[0]
            py = t[1] + R[1, 1] * self._offset - o[1]
            q = self._query.query(c * px + s * py, -s * px + c * py)
            d, nx, ny = q.d, q.nx, q.ny
            # Sphere on a convex body: the normal runs through the tip centre and the nearest
            # boundary point; inward = minus the profile's outward normal.
            out.append((-(c * nx - s * ny), -(s * nx + c * ny), self._r - d))
        return out

    def _calc_gaps(self, context, output):
        output.SetFromVector([g[2] for g in self._geometry(context)])

    def _calc(self, context, output):
        geometry = self._geometry(context)
        out = []
        for nx, ny, dx in geometry:
            out += [0.0, 0.0, math.nan, math.nan, nx, ny, dx]
        results: ContactResults = self._results.Eval(context)
        for k in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(k)
            surface = info.contact_surface()
            id_M, id_N = surface.id_M(), surface.id_N()
            if id_M == self._obj:  # F_Ac_W acts on M's body
                other, sign = id_N, 1.0
            elif id_N == self._obj:
                other, sign = id_M, -1.0
            else:
                continue
            if other not in self._tips:
                continue
            i = self._tips.index(other)
            F = info.F_Ac_W().translational()
            fx, fy = sign * F[0], sign * F[1]
            nx, ny = geometry[i][:2]
            c = surface.centroid()
            base = i * CONTACT_SIZE
            # f along n, λ along t = R(90°) n
            out[base: base + 4] = [fx * nx + fy * ny, fy * nx - fx * ny, c[0], c[1]]
        output.SetFromVector(out)


class HydroelasticBackend(Backend):
    """A discrete (SAP) MultibodyPlant with compliant-hydroelastic tips (module docstring)."""

    name = "hydroelastic"
    implicit_damping = True
    # The acceptance bounds: parallel faces 0.1° parallelism and 0.2° on eq. 27; other shapes
    # 0.3° on every angle relation; 0.02 N; 1e-3 rad/s.
    tolerances = {"parallel_deg": 0.1, "parallel_deg_other": 0.3, "force_N": 0.02,
                  "angle_deg": 0.2, "angle_deg_other": 0.3, "speed": 1e-3, "dx2": None}
    # Section 6's cases (drake_pinch.reproduce.section6): the hydroelastic tips settle within
    # ~2 s; on them the disk at γ_s = 0° and 90° keeps rolling along its equilibrium manifold
    # (5.7e-4-1e-3 rad/s at 5 s: never settles), and the half-disk at γ_s = 0° and its
    # transition end 0.42° off eq. (27) (tolerance 0.3°: never reached).
    section6 = {"duration": 5.0, "scheme": None, "style": "-"}

    def add_to(self, builder) -> PlantPorts:
        s = self.scenario
        # simulation.plant is Drake's MultibodyPlantConfig (default: SAP, hydroelastic, 4 ms).
        plant, scene_graph = AddMultibodyPlant(s.simulation.plant, builder)
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
        fingers, planar = load_pinch_models(plant, s)  # the welds and joints of the drawing
        obj_body = planar.child_body()
        for inst in fingers:
            for j in range(3):
                # The SDFormat parser gives each revolute joint an actuator.
                act = plant.GetJointActuatorByName(f"joint{j + 1}", inst)
                act.set_controller_gains(PdControllerGains(p=0.0, d=s.controller.k_v))
        plant.Finalize()
        for i, inst in enumerate(fingers):
            for j in range(3):  # actuation vector = [u1; u2]
                act = plant.GetJointActuatorByName(f"joint{j + 1}", inst)
                assert act.input_start() == 3 * i + j

        splitter = builder.AddSystem(StateSplitter(plant, fingers, planar))
        builder.Connect(plant.get_state_output_port(), splitter.get_input_port())
        tip_bodies = self._connect_pd_and_find_contacts(builder, plant, fingers, obj_body)
        profile = profile_for(s.object)
        reporter = builder.AddSystem(ContactReporter(
            plant, self._tip_geoms, self._obj_geom, tip_bodies, obj_body, profile,
            s.tips.radius, s.fingers.lengths[2]))
        builder.Connect(plant.get_contact_results_output_port(),
                        reporter.GetInputPort("contact_results"))
        builder.Connect(plant.get_body_poses_output_port(), reporter.GetInputPort("body_poses"))
        self._plant, self._scene_graph = plant, scene_graph
        self._fingers, self._planar = fingers, planar
        self.ports = PlantPorts(
            torque_input=plant.get_actuation_input_port(),
            finger_state=splitter.GetOutputPort("finger_state"),
            object_state=splitter.GetOutputPort("object_state"),
            contacts=reporter.GetOutputPort("contacts"),
            scene_graph=scene_graph,
            plant=plant,
            gaps=reporter.GetOutputPort("gaps"),
        )
        return self.ports

    def _connect_pd_and_find_contacts(self, builder, plant, fingers, obj_body) -> list:
        """Zero desired states for the fingers' PD actuators (kp = 0: only their implicit
        damping acts), and the tip and object collision geometries (self._tip_geoms,
        self._obj_geom); returns the tip bodies (link 3 of each finger)."""
        for inst in fingers:
            size = plant.get_desired_state_input_port(inst).size()
            zero = builder.AddSystem(ConstantVectorSource(np.zeros(size)))
            builder.Connect(zero.get_output_port(), plant.get_desired_state_input_port(inst))
        tip_bodies = [plant.GetBodyByName("link3", m) for m in fingers]
        self._tip_geoms = [plant.GetCollisionGeometriesForBody(b)[0] for b in tip_bodies]
        self._obj_geom = plant.GetCollisionGeometriesForBody(obj_body)[0]
        return tip_bodies

    def log_period(self, requested: float) -> float:
        # A discrete plant's state changes once per step: a finer log would repeat each held
        # sample (4x the samples and simulator stops at the default 1 ms for no information),
        # so the log is at most one sample per step; Result.t is the clock actually used.
        return max(requested, self.scenario.simulation.plant.time_step)

    def nominal_depth(self, force: float) -> float:
        # F = πE d² (1 - 2d/3R) ≈ πE d² for a compliant sphere on a rigid face (docs/design.md).
        return float(np.sqrt(force / (np.pi * self.scenario.tips.hydroelastic_modulus)))

    def set_state(self, root_context, q, v, xo, vo) -> None:
        plant = self._plant
        ctx = plant.GetMyMutableContextFromRoot(root_context)
        for k, inst in enumerate(self._fingers):
            plant.SetPositions(ctx, inst, np.asarray(q[3 * k: 3 * k + 3]))
            plant.SetVelocities(ctx, inst, np.asarray(v[3 * k: 3 * k + 3]))
        self._planar.set_pose(ctx, xo[:2], xo[2])
        self._planar.set_translational_velocity(ctx, vo[:2])
        self._planar.set_angular_velocity(ctx, vo[2])

    def static_normal_forces(self, root_context, q, xo) -> tuple[float, float]:
        self.set_state(root_context, q, np.zeros(6), xo, np.zeros(3))
        return tip_normal_forces(self._scene_graph, root_context, self._obj_geom,
                                 self._tip_geoms)


def tip_normal_forces(scene_graph, root_context, obj_geom, tip_geoms, R_PW=None
                      ) -> tuple[float, float]:
    """Each tip's hydroelastic normal force on the object at rest, from the contact surfaces
    of the SceneGraph's current poses: |Σ area · pressure · normal| over the polygons, in the
    grasp plane (R_PW rotates world vectors into it; None: the plane is the world's x-y)."""
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(
        root_context))
    forces = [0.0, 0.0]
    for surface in query.ComputeContactSurfaces(HydroelasticContactRepresentation.kPolygon):
        ids = (surface.id_M(), surface.id_N())
        if obj_geom not in ids:
            continue
        other = ids[1] if ids[0] == obj_geom else ids[0]
        if other not in tip_geoms:
            continue
        e = surface.poly_e_MN()
        total = np.zeros(3)
        for f in range(surface.num_faces()):
            total += surface.area(f) * e.EvaluateCartesian(f, surface.centroid(f)) \
                * surface.face_normal(f)
        if R_PW is not None:
            total = R_PW @ total
        forces[tip_geoms.index(other)] = float(np.linalg.norm(total[:2]))
    return tuple(forces)
