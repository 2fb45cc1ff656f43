"""Section 7's prototype hand in 3-D: a discrete (SAP) MultibodyPlant with gravity, two 4-DOF
fingers with compliant-hydroelastic silicone tips and a free (6-DOF) rigid-hydroelastic object.

The fingers and objects come from ``models/prototype/`` (backends.proto_models, which holds the
readings of Tables III and V). The grasp-plane frame {P} is placed in the world by
``hand.position`` / ``hand.rpy_deg`` (default: the plane horizontal, gravity along -z of {P};
the reasons are in drake_pinch.scenario.Hand); finger 1's base is at the origin of {P}, finger
2's at x = ``fingers.spacing``.

Joints. The controller (the same PinchController as for the planar plants) drives joints 2-4
of each finger. Joint 1 is held by the paper's PD (``hand.joint1_kp``, ``hand.joint1_kd``),
applied implicitly by the plant: its actuator is PD-controlled towards q = 0, so SAP integrates
it at the end of each step, as the hydroelastic backend does with the controller's damping. The
controller's damping -k_v q̇ on joints 2-4 is implicit in the same way, unless the digital loop
estimates the velocities (``digital.velocity_estimate``): the hardware damps with the estimate,
so the full eq. (11) torque then goes through the loop and the plant adds no damping.

Drive train and tips. ``hand.drive`` adds joint friction, reflected rotor inertia and the DC
motors' back-EMF damping to the plant (drake_pinch.drive; all off by default). With
``tips.model: deformable`` each tip is a FEM sphere of Drake's DeformableModel fixed to link 3
instead of the compliant-hydroelastic mesh (SAP only); the observer then reads the tips' forces
from the deformable contact results, and the initial-state solver uses Hertz's law.

Ports. The planar ports of the contract are the grasp-plane projections: finger_state holds
joints 2-4, object_state the object's COM and yaw in {P}, contacts the Section 4 quantities from
the in-plane components of the contact force and of the object's inward normal (the out-of-plane
part, which carries the object's weight when the plane is horizontal, is left out). The 3-D
ports (drake_pinch.backends.PlantPorts) carry the rest. Only the tips and the object have
collision geometry, and tip-tip contact is filtered out, so only tip-object pairs are in contact.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.geometry import (
    CollisionFilterDeclaration,
    GeometrySet,
)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, ContactResults
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain

from ..drive import back_emf_damping
from ..gamma import gamma_at
from ..models import MODELS_DIR, PACKAGE
from ..profiles import profile_for
from ..settle import REST_WINDOW
from . import CONE_SIZE, CONTACT_SIZE, SLIP_MARGIN, PlantPorts
from .hydroelastic import HydroelasticBackend, tip_normal_forces
from .proto_models import prototype_sources

CONTACT3D_FIELDS = ("cx", "cy", "cz", "nx", "ny", "nz", "Fx", "Fy", "Fz")
CONTACT3D_SIZE = len(CONTACT3D_FIELDS)


def plane_pose(s) -> RigidTransform:
    """X_WP, the grasp-plane frame {P} in the world (hand.position, hand.rpy_deg)."""
    return RigidTransform(RollPitchYaw(np.radians(s.hand.rpy_deg)), np.asarray(s.hand.position))


class _Geometry:
    """Signed distance and outward normal of the object's exact shape, in its body frame (plain
    floats: it runs at every log time)."""

    def __init__(self, spec):
        self.shape = spec.shape
        self.h = spec.side / 2 if spec.shape == "cube" else None
        self.R = spec.radius
        self.profile = profile_for(spec) if spec.shape == "mesh" else None

    def query(self, x: float, y: float, z: float) -> tuple[float, tuple[float, float, float]]:
        if self.shape == "sphere":
            d = math.sqrt(x * x + y * y + z * z)
            return d - self.R, (x / d, y / d, z / d)
        if self.shape == "cube":
            h = self.h
            q = (abs(x) - h, abs(y) - h, abs(z) - h)
            if q[0] > 0 or q[1] > 0 or q[2] > 0:
                e = (x - min(max(x, -h), h), y - min(max(y, -h), h), z - min(max(z, -h), h))
                d = math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2)
                return d, (e[0] / d, e[1] / d, e[2] / d)
            k = 0 if q[0] >= q[1] and q[0] >= q[2] else (1 if q[1] >= q[2] else 2)
            n = [0.0, 0.0, 0.0]
            n[k] = math.copysign(1.0, (x, y, z)[k]) if (x, y, z)[k] != 0 else 1.0
            return q[k], (n[0], n[1], n[2])
        # A user mesh: its outline in the grasp plane (a prism's exact section).
        r = self.profile.query(np.array([x, y]))
        return float(r.distance), (float(r.normal[0]), float(r.normal[1]), 0.0)


def _rotation_from_quaternion(w, x, y, z):
    """R (rows, plain floats) of the unit quaternion (w, x, y, z) (normalised first)."""
    s = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w * s, x * s, y * s, z * s
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def _mv(R, v):
    return (R[0][0] * v[0] + R[0][1] * v[1] + R[0][2] * v[2],
            R[1][0] * v[0] + R[1][1] * v[1] + R[1][2] * v[2],
            R[2][0] * v[0] + R[2][1] * v[1] + R[2][2] * v[2])


def _mtv(R, v):  # R^T v
    return (R[0][0] * v[0] + R[1][0] * v[1] + R[2][0] * v[2],
            R[0][1] * v[0] + R[1][1] * v[1] + R[2][1] * v[2],
            R[0][2] * v[0] + R[1][2] * v[1] + R[2][2] * v[2])


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


class ProtoObserver(LeafSystem):
    """Plant outputs → the port contract (planar projections in {P}) and the 3-D ports.

    The object's pose and velocity are read from the plant's state (its quaternion floating
    joint: q = [w x y z, p_WO], v = [ω_WO, v_WO] in {W}); the tips' centres from the body
    poses; the forces and centroids from the contact results. All outputs of one context are
    computed in one pass in plain floats (it runs at every log time; numpy on 3-vectors costs
    more than the arithmetic) and memoised on (time, plant state).
    """

    def __init__(self, backend, plant, fingers, obj_body, tip_bodies, tip_geoms, obj_geom):
        super().__init__()
        s = backend.scenario
        nq = plant.num_positions()
        idx = {}
        for j in (1, 2, 3, 4):
            joints = [plant.GetJointByName(f"joint{j}", m) for m in fingers]
            idx[j] = ([jt.position_start() for jt in joints],
                      [jt.velocity_start() for jt in joints])
        q234 = [idx[j][0][i] for i in range(2) for j in (2, 3, 4)]
        v234 = [idx[j][1][i] for i in range(2) for j in (2, 3, 4)]
        self._finger_idx = np.array(q234 + [nq + v for v in v234], dtype=int)
        self._held_idx = np.array(idx[1][0] + [nq + v for v in idx[1][1]], dtype=int)
        self._oq = obj_body.floating_positions_start()
        self._ov = nq + obj_body.floating_velocities_start_in_v()
        self._p_OCm = tuple(float(c) for c in obj_body.default_com())
        self._tips = [int(b.index()) for b in tip_bodies]
        self._tip_geoms, self._obj_geom = list(tip_geoms), obj_geom
        # GeometryIds as ints (comparing GeometryId objects costs ~6 µs through pybind)
        self._tip_ids = [int(g.get_value()) for g in tip_geoms]
        self._obj_id = int(obj_geom.get_value())
        self._L3 = float(s.fingers.lengths[2])  # tip centre at (0, L3, 0) in link 3
        self._r = s.tips.radius
        self._mu = float(s.tips.friction)  # tip and object alike (proto_models)
        self._geometry = _Geometry(s.object)
        X_WP = plane_pose(s)
        self._R_WP = tuple(tuple(r) for r in X_WP.rotation().matrix().tolist())
        self._p_WP = tuple(X_WP.translation().tolist())
        self._memo = None
        self._x = self.DeclareVectorInputPort("plant_state", plant.num_multibody_states())
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate())
        self._results = self.DeclareAbstractInputPort(
            "contact_results", plant.get_contact_results_output_port().Allocate())
        self.DeclareVectorOutputPort("finger_state", 12, self._calc_finger)
        self.DeclareVectorOutputPort("object_state", 6, self._out(0))
        self.DeclareVectorOutputPort("contacts", 2 * CONTACT_SIZE, self._out(2))
        self.DeclareVectorOutputPort("contacts_3d", 2 * CONTACT3D_SIZE, self._out(3))
        self.DeclareVectorOutputPort("object_pose_3d", 13, self._out(1))
        self.DeclareVectorOutputPort("held_joints", 4, self._calc_held)
        self.DeclareVectorOutputPort("contact_cone", 2 * CONE_SIZE, self._out(4))

    def _calc_finger(self, context, out):
        out.SetFromVector(self._x.Eval(context)[self._finger_idx])

    def _calc_held(self, context, out):
        out.SetFromVector(self._x.Eval(context)[self._held_idx])

    def _out(self, k):
        def calc(context, out):
            out.SetFromVector(self._all(context)[k])
        return calc

    def _all(self, context):
        """(object_state, object_pose_3d, contacts, contacts_3d, contact_cone) of this
        context."""
        x = self._x.Eval(context)
        key = (context.get_time(), x.tobytes())
        if self._memo is not None and self._memo[0] == key:
            return self._memo[1]
        R_WP, p_WP = self._R_WP, self._p_WP
        qo = x[self._oq: self._oq + 7].tolist()
        vo = x[self._ov: self._ov + 6].tolist()
        R_WO = _rotation_from_quaternion(*qo[:4])
        p_WO = qo[4:7]
        r = _mv(R_WO, self._p_OCm)
        p = (p_WO[0] + r[0], p_WO[1] + r[1], p_WO[2] + r[2])  # COM in {W}
        w = tuple(vo[:3])
        wxr = _cross(w, r)
        v = (vo[3] + wxr[0], vo[4] + wxr[1], vo[5] + wxr[2])
        # {P}: p_P = R_PW (p - p_WP); yaw of R_PO = R_PW R_WO from its first column.
        p_P = _mtv(R_WP, (p[0] - p_WP[0], p[1] - p_WP[1], p[2] - p_WP[2]))
        v_P, w_P = _mtv(R_WP, v), _mtv(R_WP, w)
        col0 = _mtv(R_WP, (R_WO[0][0], R_WO[1][0], R_WO[2][0]))
        obj = [p_P[0], p_P[1], math.atan2(col0[1], col0[0]), v_P[0], v_P[1], w_P[2]]
        qn = 1.0 / math.sqrt(qo[0] ** 2 + qo[1] ** 2 + qo[2] ** 2 + qo[3] ** 2)
        pose = [*p, qo[0] * qn, qo[1] * qn, qo[2] * qn, qo[3] * qn, *w, *v]

        poses = self._poses.Eval(context)
        planar = [0.0] * (2 * CONTACT_SIZE)
        spatial = [math.nan] * (2 * CONTACT3D_SIZE)
        n2s = []
        for i, b in enumerate(self._tips):
            X = poses[b].GetAsMatrix34().tolist()  # p_WT = p_WL + L3 · (y of link 3)
            p_WT = (X[0][3] + self._L3 * X[0][1], X[1][3] + self._L3 * X[1][1],
                    X[2][3] + self._L3 * X[2][1])
            p_OT = _mtv(R_WO, (p_WT[0] - p_WO[0], p_WT[1] - p_WO[1], p_WT[2] - p_WO[2]))
            d, n_O = self._geometry.query(*p_OT)
            n_W = _mv(R_WO, n_O)
            n_W = (-n_W[0], -n_W[1], -n_W[2])  # inward object normal
            n_P = _mtv(R_WP, n_W)
            m = math.hypot(n_P[0], n_P[1])
            n2 = (n_P[0] / m, n_P[1] / m)
            n2s.append(n2)
            planar[i * CONTACT_SIZE:(i + 1) * CONTACT_SIZE] = [0.0, 0.0, math.nan, math.nan,
                                                               n2[0], n2[1], self._r - d]
            spatial[i * CONTACT3D_SIZE + 3: i * CONTACT3D_SIZE + 9] = [*n_W, 0.0, 0.0, 0.0]
        def put(i, F, c_W):
            """Tip i's contact: F (N) on the object at c_W, both in {W}."""
            F_P = _mtv(R_WP, F)
            c_P = _mtv(R_WP, (c_W[0] - p_WP[0], c_W[1] - p_WP[1], c_W[2] - p_WP[2]))
            n2 = n2s[i]
            base = i * CONTACT_SIZE
            planar[base: base + 4] = [F_P[0] * n2[0] + F_P[1] * n2[1],
                                      -F_P[0] * n2[1] + F_P[1] * n2[0], c_P[0], c_P[1]]
            b3 = i * CONTACT3D_SIZE
            spatial[b3: b3 + 3] = c_W
            spatial[b3 + 6: b3 + 9] = F

        results: ContactResults = self._results.Eval(context)
        for k in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(k)
            surface = info.contact_surface()
            id_M, id_N = surface.id_M().get_value(), surface.id_N().get_value()
            if id_M == self._obj_id:
                other = id_N
            elif id_N == self._obj_id:
                other = id_M
            else:
                continue
            if other not in self._tip_ids:
                continue
            F = info.F_Ac_W().translational().tolist()
            if id_M != self._obj_id:  # F_Ac_W acts on M's body; F_obj on the object
                F = [-F[0], -F[1], -F[2]]
            put(self._tip_ids.index(other), F, surface.centroid().tolist())
        for k in range(results.num_deformable_contacts()):  # tips.model "deformable"
            info = results.deformable_contact_info(k)
            id_A, id_B = info.id_A().get_value(), info.id_B().get_value()
            other = id_B if id_A == self._obj_id else id_A
            if self._obj_id not in (id_A, id_B) or other not in self._tip_ids:
                continue
            F = info.F_Ac_W().translational().tolist()  # on A's body, at the mesh centroid
            if id_A != self._obj_id:
                F = [-F[0], -F[1], -F[2]]
            put(self._tip_ids.index(other), F, info.contact_mesh().centroid().tolist())
        cone = [math.nan] * (2 * CONE_SIZE)
        for i in range(2):
            b3 = i * CONTACT3D_SIZE
            n, F = spatial[b3 + 3: b3 + 6], spatial[b3 + 6: b3 + 9]
            fn = F[0] * n[0] + F[1] * n[1] + F[2] * n[2]
            if not fn > 0:  # no contact (NaN) or no push
                continue
            ft = (F[0] - fn * n[0], F[1] - fn * n[1], F[2] - fn * n[2])
            ftz = ft[0] * R_WP[0][2] + ft[1] * R_WP[1][2] + ft[2] * R_WP[2][2]
            ftn = math.sqrt(ft[0] ** 2 + ft[1] ** 2 + ft[2] ** 2)
            margin = ftn / (self._mu * fn) if self._mu > 0 else math.inf
            cone[i * CONE_SIZE:(i + 1) * CONE_SIZE] = [fn, ftn, ftz, margin,
                                                       float(margin >= SLIP_MARGIN)]
        out = (obj, pose, planar, spatial, cone)
        self._memo = (key, out)
        return out


class PrototypeBackend(HydroelasticBackend):
    """Section 7's prototype hand (module docstring)."""

    name = "prototype"
    implicit_damping = True  # per instance: False with digital.velocity_estimate
    # Section 4's world (gravity off, ideal sensing): 0.3° on the cube; 0.02 N; 1e-2 rad/s
    # (the bound on the joint speeds at the end of a hold).
    tolerances = {"parallel_deg": 0.3, "parallel_deg_other": 0.3, "force_N": 0.02,
                  "angle_deg": 0.3, "angle_deg_other": 0.3, "speed": 1e-2, "dx2": None}
    # "Joints at rest" judges the mean of the true joint speeds over this window (s;
    # drake_pinch.settle.rest_speed): the discrete 3-D plant's speeds jitter under gravity.
    rest_window = REST_WINDOW
    section6 = None  # Section 7's hand, not one of Section 6's planar plants

    @classmethod
    def start_for_gamma(cls, scenario, gamma0_deg: float) -> dict:
        """The hand's start for γ_s(0) = gamma0_deg: the scenario's own start moved with γ_s(0):
        φ2(0) - φ1(0) keeps its offset from the scenario's γ_s(0) (+10° in both presets: the
        paper's "initial non-stable position") and φ1(0) moves by half the change, so the
        presets' symmetric split φ1 = -(φ2 - φ1)/2 stays. The one place both `drake-pinch run
        proto-* --gamma-deg G` and reproduce --section 7's cases take the start from."""
        shift = gamma0_deg - math.degrees(gamma_at(scenario.controller.gamma, 0.0))
        return {"initial.relative_orientation_deg":
                scenario.initial.relative_orientation_deg + shift,
                "initial.phi1_deg": scenario.initial.phi1_deg - shift / 2}
    def __init__(self, scenario):
        super().__init__(scenario)
        self.implicit_damping = not scenario.digital.velocity_estimate

    def add_to(self, builder) -> PlantPorts:
        s = self.scenario
        plant, scene_graph = AddMultibodyPlant(s.simulation.plant, builder)
        if not s.hand.gravity:
            plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
        X_WP = plane_pose(s)
        self._deformable = s.tips.model == "deformable"
        sources = prototype_sources(s, "none" if self._deformable else "rings")
        fingers = []
        for i, x in enumerate((0.0, s.fingers.spacing)):
            (inst,) = _load(plant, sources["finger"], f"finger{i + 1}")
            plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", inst),
                             X_WP @ RigidTransform([x, 0.0, 0.0]))
            fingers.append(inst)
        (obj_inst,) = _load(plant, sources["object"], "")
        obj_body = plant.GetBodyByName("object", obj_inst)
        # The motors' back-EMF damping (hand.drive.motor) is the plant's too (drake_pinch.drive).
        kd = (s.controller.k_v if self.implicit_damping else 0.0) + back_emf_damping(s)
        # Joint 1's PD at the joint; gains read at the motor shaft are reflected by N².
        n2 = s.hand.gear_ratio**2 if s.hand.joint1_gains_at_motor else 1.0
        for inst in fingers:
            plant.GetJointActuatorByName("joint1", inst).set_controller_gains(
                PdControllerGains(p=n2 * s.hand.joint1_kp, d=n2 * s.hand.joint1_kd))
            for j in (2, 3, 4):
                plant.GetJointActuatorByName(f"joint{j}", inst).set_controller_gains(
                    PdControllerGains(p=0.0, d=kd))
        _add_drive_train(plant, fingers, s)
        if self._deformable:
            self._fem_tips = _add_deformable_tips(plant, fingers, s)
        plant.Finalize()
        # The six controller torques [u1; u2] into the eight actuators (joint 1 gets none: its
        # PD is the plant's).
        B = np.zeros((plant.num_actuated_dofs(), 6))
        for i, inst in enumerate(fingers):
            for j in (2, 3, 4):
                act = plant.GetJointActuatorByName(f"joint{j}", inst)
                B[act.input_start(), 3 * i + j - 2] = 1.0
        select = builder.AddSystem(MatrixGain(B))
        select.set_name("joints_2_to_4")
        builder.Connect(select.get_output_port(), plant.get_actuation_input_port())
        tip_bodies = self._connect_pd_and_find_contacts(builder, plant, fingers, obj_body)
        self._tip_bodies = tip_bodies
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeWithin(GeometrySet(self._tip_geoms)))
        obs = builder.AddSystem(ProtoObserver(self, plant, fingers, obj_body, tip_bodies,
                                              self._tip_geoms, self._obj_geom))
        obs.set_name("prototype_observer")
        builder.Connect(plant.get_state_output_port(), obs.GetInputPort("plant_state"))
        builder.Connect(plant.get_body_poses_output_port(), obs.GetInputPort("body_poses"))
        builder.Connect(plant.get_contact_results_output_port(),
                        obs.GetInputPort("contact_results"))
        self._plant, self._scene_graph = plant, scene_graph
        self._fingers, self._obj_body, self._X_WP = fingers, obj_body, X_WP
        self.ports = PlantPorts(
            torque_input=select.get_input_port(),
            finger_state=obs.GetOutputPort("finger_state"),
            object_state=obs.GetOutputPort("object_state"),
            contacts=obs.GetOutputPort("contacts"),
            scene_graph=scene_graph,
            plant=plant,
            contacts_3d=obs.GetOutputPort("contacts_3d"),
            object_pose_3d=obs.GetOutputPort("object_pose_3d"),
            held_joints=obs.GetOutputPort("held_joints"),
            plane_pose=X_WP,
            contact_cone=obs.GetOutputPort("contact_cone"),
        )
        return self.ports

    def _connect_pd_and_find_contacts(self, builder, plant, fingers, obj_body) -> list:
        tip_bodies = [plant.GetBodyByName("link3", m) for m in fingers]
        if not self._deformable:
            return super()._connect_pd_and_find_contacts(builder, plant, fingers, obj_body)
        for inst in fingers:  # as the hydroelastic backend's, with the FEM tips' geometries
            size = plant.get_desired_state_input_port(inst).size()
            zero = builder.AddSystem(ConstantVectorSource(np.zeros(size)))
            builder.Connect(zero.get_output_port(), plant.get_desired_state_input_port(inst))
        dm = plant.deformable_model()
        self._tip_geoms = [dm.GetGeometryId(b) for b, _ in self._fem_tips]
        self._obj_geom = plant.GetCollisionGeometriesForBody(obj_body)[0]
        return tip_bodies

    def _hertz_forces(self, root_context) -> tuple[float, float]:
        """Each FEM tip's Hertz force (_hertz_depth inverted) at its geometric overlap with the
        object in the current pose."""
        s = self.scenario
        plant = self._plant
        ctx = plant.GetMyContextFromRoot(root_context)
        X_OW = plant.EvalBodyPoseInWorld(ctx, self._obj_body).inverse()
        geometry = _Geometry(s.object)
        R_object = s.object.radius if s.object.shape == "sphere" else math.inf
        forces = []
        for link3 in self._tip_bodies:
            p_WT = plant.EvalBodyPoseInWorld(ctx, link3).multiply(
                np.array([0.0, s.fingers.lengths[2], 0.0]))
            d, _ = geometry.query(*X_OW.multiply(p_WT).tolist())
            delta = max(0.0, s.tips.radius - d)
            unit = _hertz_depth(s, 1.0, R_object)  # δ at 1 N; F ∝ δ^(3/2)
            forces.append((delta / unit) ** 1.5)
        return tuple(forces)

    def nominal_depth(self, force: float) -> float:
        if self.scenario.tips.model != "deformable":
            return super().nominal_depth(force)
        return _hertz_depth(self.scenario, force, math.inf)

    def add_observers(self, builder, sources) -> dict:
        p = self.ports
        out = {"contacts_3d": p.contacts_3d, "object_pose_3d": p.object_pose_3d,
               "held_joints": p.held_joints, "contact_cone": p.contact_cone}
        if builder.HasSubsystemNamed("dc_motors"):  # hand.drive.motor: V per driven joint
            out["motor_voltage"] = builder.GetSubsystemByName("dc_motors").GetOutputPort(
                "voltage")
        return out

    def set_state(self, root_context, q, v, xo, vo) -> None:
        plant = self._plant
        ctx = plant.GetMyMutableContextFromRoot(root_context)
        for k, inst in enumerate(self._fingers):
            plant.SetPositions(ctx, inst, np.concatenate([[0.0], q[3 * k: 3 * k + 3]]))
            plant.SetVelocities(ctx, inst, np.concatenate([[0.0], v[3 * k: 3 * k + 3]]))
        R_WP = self._X_WP.rotation()
        R_WO = R_WP @ RotationMatrix.MakeZRotation(float(xo[2]))
        p_WCm = self._X_WP.multiply(np.array([xo[0], xo[1], 0.0]))
        p_WO = p_WCm - R_WO.matrix() @ self._obj_body.default_com()
        plant.SetFreeBodyPose(ctx, self._obj_body, RigidTransform(R_WO, p_WO))
        from pydrake.multibody.math import SpatialVelocity

        w_W = R_WP.matrix() @ np.array([0.0, 0.0, vo[2]])
        v_W = R_WP.matrix() @ np.array([vo[0], vo[1], 0.0])
        v_Wo = v_W - np.cross(w_W, R_WO.matrix() @ self._obj_body.default_com())
        plant.SetFreeBodySpatialVelocity(ctx, self._obj_body, SpatialVelocity(w_W, v_Wo))
        if self._deformable:  # each FEM tip undeformed, where its link 3 puts it, at rest
            dm = plant.deformable_model()
            for (body_id, X_BA), link3 in zip(self._fem_tips, self._tip_bodies):
                X_WA = plant.EvalBodyPoseInWorld(ctx, link3) @ X_BA
                p_A = dm.GetReferencePositions(body_id).reshape(-1, 3)
                p_W = p_A @ X_WA.rotation().matrix().T + X_WA.translation()
                dm.SetPositions(ctx, body_id, np.asfortranarray(p_W.T))  # 3 x N
                dm.SetVelocities(ctx, body_id, np.zeros((3, len(p_W)), order="F"))

    def static_normal_forces(self, root_context, q, xo) -> tuple[float, float]:
        self.set_state(root_context, q, np.zeros(6), xo, np.zeros(3))
        if self._deformable:
            return self._hertz_forces(root_context)
        return tip_normal_forces(self._scene_graph, root_context, self._obj_geom,
                                 self._tip_geoms, self._X_WP.rotation().inverse().matrix())


def _hertz_depth(s, force: float, R_object: float) -> float:
    """Hertz's approach δ of an elastic sphere (tips.radius, E, ν) pressed with `force` on a
    rigid sphere of radius R_object (math.inf: a face): F = 4/3 E* √R* δ^(3/2), E* = E/(1-ν²),
    1/R* = 1/r + 1/R_object. The FEM tips' stand-in for the initial-state solver."""
    t = s.tips
    E_star = t.fem_youngs_modulus / (1 - t.fem_poissons_ratio**2)
    R_star = 1.0 / (1.0 / t.radius + 1.0 / R_object)
    return (3 * force / (4 * E_star * math.sqrt(R_star))) ** (2 / 3)


def _add_deformable_tips(plant, fingers, s) -> list:
    """tips.model "deformable": one FEM sphere (tips.radius, tips.fem_*) per finger, registered
    with Drake's DeformableModel and fixed to link 3 at the tip centre by the vertices of its
    core (tips.fem_core_fraction); returns [(DeformableBodyId, X_BA)], X_BA the pose of the
    body's reference mesh (centred at its origin) in link 3."""
    from pydrake.geometry import (
        AddContactMaterial,
        GeometryInstance,
        IllustrationProperties,
        ProximityProperties,
        Rgba,
        Sphere,
    )
    from pydrake.multibody.fem import DeformableBodyConfig
    from pydrake.multibody.plant import CoulombFriction

    t = s.tips
    config = DeformableBodyConfig()
    config.set_youngs_modulus(t.fem_youngs_modulus)
    config.set_poissons_ratio(t.fem_poissons_ratio)
    config.set_mass_density(t.fem_mass_density)
    config.set_stiffness_damping_coefficient(t.fem_stiffness_damping)
    proximity = ProximityProperties()
    AddContactMaterial(friction=CoulombFriction(t.friction, t.friction), properties=proximity)
    illustration = IllustrationProperties()
    illustration.AddProperty("phong", "diffuse", Rgba(0.95, 0.55, 0.2, 0.85))
    dm = plant.mutable_deformable_model()
    X_BA = RigidTransform([0.0, float(s.fingers.lengths[2]), 0.0])
    out = []
    for i, inst in enumerate(fingers):
        geometry = GeometryInstance(RigidTransform(), Sphere(t.radius), f"fem_tip{i + 1}")
        geometry.set_proximity_properties(proximity)
        geometry.set_illustration_properties(illustration)
        body_id = dm.RegisterDeformableBody(geometry, config, t.fem_resolution_hint)
        dm.AddFixedConstraint(body_id, plant.GetBodyByName("link3", inst), X_BA,
                              Sphere(t.fem_core_fraction * t.radius), X_BA)
        out.append((body_id, X_BA))
    return out


def _add_drive_train(plant, fingers, s) -> None:
    """hand.drive's mechanical parts on all four joints of each finger (drake_pinch.drive):
    joint damping, a Coulomb-friction actuator per joint, the rotor inertia and gear ratio on
    every actuator of a joint (the plant takes one actuator's reflected inertia per joint)."""
    dr = s.hand.drive
    for inst in fingers:
        for j in (1, 2, 3, 4):
            joint = plant.GetJointByName(f"joint{j}", inst)
            actuators = [plant.GetJointActuatorByName(f"joint{j}", inst)]
            if dr.joint_viscous > 0:
                joint.set_default_damping(dr.joint_viscous)
            if dr.joint_coulomb > 0:
                friction = plant.AddJointActuator(f"joint{j}_friction", joint, dr.joint_coulomb)
                friction.set_controller_gains(
                    PdControllerGains(p=0.0, d=dr.joint_coulomb / dr.coulomb_speed))
                actuators.append(friction)
            if dr.rotor_inertia > 0:
                for act in actuators:
                    act.set_default_rotor_inertia(dr.rotor_inertia)
                    act.set_default_gear_ratio(s.hand.gear_ratio)


def _load(plant, source: str, prefix: str):
    parser = Parser(plant, prefix) if prefix else Parser(plant)
    parser.package_map().Add(PACKAGE, str(MODELS_DIR))
    if source.startswith("package://"):
        return parser.AddModels(url=source)
    return parser.AddModels(file_name=source)
