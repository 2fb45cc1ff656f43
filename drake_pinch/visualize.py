"""Meshcat visualisation of the pinch, the same for every plant backend, live and recorded.

``add_visualization(builder, ports, scenario, meshcat)`` (called by ``sim.build_diagram`` when
it is given a Meshcat) adds:

- a ``MeshcatVisualizer`` of the backend's SceneGraph (``PlantPorts.scene_graph``) for the
  illustration geometry (``/drake/visualizer``: the fingers, tips and object of the models' own
  SDFormat) and one for the proximity geometry (``/drake/proximity``, hidden by default: tick it
  in the Meshcat control tree to see the tips' hydroelastic meshes). A backend that is not a
  MultibodyPlant poses a geometry-only plant of the same SDFormat (drake_pinch.backends.drawing);
- where the backend is a MultibodyPlant (``PlantPorts.plant``), a ``ContactVisualizer`` of its
  contact forces, moments and hydroelastic pressure patches (``/drake/contact_forces``);
- :class:`PinchScene`, the overlays of the paper's figures: the fingertip line t1t2 (dark red),
  the interaction line c1c2 (purple), the contact points and the contact force on the object at
  each c_i (green arrows, ``NEWTONS_PER_METER``) from the contacts port, under ``/drake/pinch``;
- on a 3-D plant with a contact_cone port, :class:`ConeGauges`: per tip, the
  friction-cone margin |f_t| / (μ f_n) (the whole 3-D tangential force) as a bar beside the
  tip's finger base, ``GAUGE_LENGTH`` long at the cone's edge (a grey frame marks 1; the bar
  turns red when the tip slips), under ``/drake/pinch/cone``, and as the value of a read-out
  slider per tip (``CONE_READOUTS``) in the live page.

Every transform and property :class:`PinchScene` sends carries the context time, so a Meshcat
recording (:meth:`Visualization.start_recording`) captures it along with Drake's visualizers;
lines and arrows are fixed unit shapes moved and scaled by transforms and "scale" properties for
that reason (Meshcat animations cannot change geometry). The one thing a recording cannot follow
is the shape of the ContactVisualizer's hydroelastic pressure patches: the HTML shows each
patch's last shape, carried along by its recorded centroid.

Meshcat listens on localhost only (:func:`start_meshcat`); pydrake's ``StartMeshcat()`` listens
on every interface.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    Box,
    Cylinder,
    Meshcat,
    MeshcatCone,
    MeshcatParams,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    Role,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from .backends import CONTACT_SIZE, PlantPorts
from .fingers.kinematics import finger_models
from .scenario import Scenario

PREFIX = "pinch"  # PinchScene's Meshcat path, under /drake
FPS = 64.0  # publish rate of every visualizer, and frame rate of recordings
NEWTONS_PER_METER = 400.0  # arrow length: 4 N draws 10 mm
FORCE_THRESHOLD = 0.01  # N; weaker contact forces are not drawn

# Overlay colours (the bodies keep their SDFormat colours, drawn by the MeshcatVisualizer).
TIP_LINE_RGBA = Rgba(0.75, 0.05, 0.05, 1.0)  # t1 t2
CONTACT_LINE_RGBA = Rgba(0.55, 0.1, 0.8, 1.0)  # c1 c2
FORCE_RGBA = Rgba(0.1, 0.65, 0.2, 1.0)
POINT_RGBA = Rgba(0.1, 0.1, 0.1, 1.0)


GAUGE_LENGTH = 0.02  # m: a cone-margin bar at |f_t| = μ f_n (the edge of the cone)
GAUGE_OK_RGBA = Rgba(0.1, 0.5, 0.9, 0.9)
GAUGE_SLIP_RGBA = Rgba(0.9, 0.1, 0.1, 0.9)
GAUGE_FRAME_RGBA = Rgba(0.5, 0.5, 0.5, 0.35)
CONE_READOUTS = ("tip 1 |f_t|/(mu f_n)", "tip 2 |f_t|/(mu f_n)")  # read-out sliders


def start_meshcat(port: int | None = None) -> Meshcat:
    """A Meshcat server on localhost (the first free port from 7000 unless `port` is given)."""
    return Meshcat(MeshcatParams(host="localhost", port=port))


def set_camera(meshcat: Meshcat, scenario: Scenario, X_WP: RigidTransform | None = None) -> None:
    """Looks at the pinch from +z of {P} (nearly top-down, so {P}'s y points up the screen),
    hides the grid and axes (metres wide; the scene is a few centimetres). X_WP: the grasp
    plane in the world for a 3-D plant (PlantPorts.plane_pose); None: {P} is the world."""
    s = scenario
    reach = sum(s.fingers.lengths) + s.tips.radius
    target = np.array([s.fingers.spacing / 2, 0.55 * reach, 0.0])
    eye = target + np.array([0.0, -0.3 * reach, 1.25 * reach])
    if X_WP is not None:
        target, eye = X_WP.multiply(target), X_WP.multiply(eye)
    meshcat.SetCameraPose(eye, target)
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetProperty("/Axes", "visible", False)


def _rz(angle: float) -> RotationMatrix:
    return RotationMatrix.MakeZRotation(angle)


class PinchScene(LeafSystem):
    """Draws the tip line t1t2, the interaction line c1c2, the contact points and the contact
    forces from the backend ports.

    Input ports:
        finger_state (12): [q1, q2, q̇1, q̇2].
        object_state (6): [x_o, y_o, θ_o, ẋ_o, ẏ_o, θ̇_o] (not drawn; kept so that every
            overlay system takes the whole port contract).
        contacts (14): per tip, backends.CONTACT_FIELDS.

    It publishes at initialization and every 1/FPS s; each SetTransform/SetProperty carries the
    context time, so it lands in a running Meshcat recording. Overlays are drawn just above the
    tips and the object (z = max(r, thickness/2) + 1 mm) so the top-down camera sees them.
    """

    def __init__(self, meshcat: Meshcat, scenario: Scenario, prefix: str = PREFIX,
                 period: float = 1.0 / FPS):
        super().__init__()
        s = scenario
        self._meshcat = meshcat
        self._prefix = prefix
        self._fingers = finger_models(s)
        self._z = max(s.tips.radius, s.object.thickness / 2) + 1e-3
        self._arrow_radius = 4e-4
        self._head = 2e-3  # arrowhead length, m
        self._finger_state = self.DeclareVectorInputPort("finger_state", 12)
        self._object_state = self.DeclareVectorInputPort("object_state", 6)
        self._contacts = self.DeclareVectorInputPort("contacts", 2 * CONTACT_SIZE)
        self.DeclareInitializationPublishEvent(self._publish)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)
        self._setup()

    # -- scene tree -----------------------------------------------------------------------
    def _path(self, *parts: str) -> str:
        return "/".join((self._prefix, *parts))

    def _setup(self) -> None:
        m = self._meshcat
        unit = np.array([[0.0, 1.0], [0.0, 0.0], [0.0, 0.0]])  # (0,0,0) -> (1,0,0)
        m.SetLine(self._path("lines", "t1t2", "unit"), unit, 3.0, TIP_LINE_RGBA)
        m.SetLine(self._path("lines", "c1c2", "unit"), unit, 3.0, CONTACT_LINE_RGBA)
        for i in (1, 2):
            m.SetObject(self._path("contact_points", f"c{i}"), Sphere(6e-4), POINT_RGBA)
            self._setup_arrow(self._path("contact_forces", f"tip{i}"))

    def _setup_arrow(self, path: str) -> None:
        """An arrow whose apex is at its frame's origin, pointing along +z; its length is set
        by the "scale" of path/shaft/scaled (a unit cylinder)."""
        m, h, rad = self._meshcat, self._head, self._arrow_radius
        flip = RotationMatrix.MakeXRotation(np.pi)
        m.SetObject(path + "/head", MeshcatCone(h, 2.5 * rad, 2.5 * rad), FORCE_RGBA)
        m.SetTransform(path + "/head", RigidTransform(flip))
        m.SetTransform(path + "/shaft", RigidTransform(flip, [0.0, 0.0, -h]))
        m.SetObject(path + "/shaft/scaled/cylinder", Cylinder(rad, 1.0), FORCE_RGBA)
        m.SetTransform(path + "/shaft/scaled/cylinder", RigidTransform([0.0, 0.0, 0.5]))

    # -- publishing -----------------------------------------------------------------------
    def _set_visible(self, path: str, visible: bool, t: float) -> None:
        # Sent at every publish, not only on change: a recording may start at any time.
        self._meshcat.SetProperty(path, "visible", visible, t)

    def _segment(self, path: str, a: np.ndarray, b: np.ndarray, t: float) -> None:
        """Moves the unit line at path/unit onto a -> b (in the plane z = overlay height)."""
        ok = np.all(np.isfinite(a)) and np.all(np.isfinite(b))
        d = b - a if ok else np.zeros(2)
        length = float(np.hypot(*d))
        visible = bool(ok and length > 1e-9)
        self._set_visible(path, visible, t)
        if visible:
            self._meshcat.SetTransform(
                path, RigidTransform(_rz(np.arctan2(d[1], d[0])), [a[0], a[1], self._z]), t)
            self._meshcat.SetProperty(path + "/unit", "scale", [length, 1.0, 1.0], t)

    def _arrow(self, path: str, apex: np.ndarray, force: np.ndarray, t: float) -> None:
        norm = float(np.hypot(*force)) if np.all(np.isfinite(force)) else 0.0
        visible = bool(np.all(np.isfinite(apex)) and norm >= FORCE_THRESHOLD)
        self._set_visible(path, visible, t)
        if not visible:
            return
        direction = np.array([force[0], force[1], 0.0]) / norm
        self._meshcat.SetTransform(
            path, RigidTransform(RotationMatrix.MakeFromOneVector(direction, 2),
                                 [apex[0], apex[1], self._z]), t)
        shaft = max(norm / NEWTONS_PER_METER - self._head, 1e-6)
        self._meshcat.SetProperty(path + "/shaft/scaled", "scale", [1.0, 1.0, shaft], t)

    def _publish(self, context) -> None:
        t = context.get_time()
        x = self._finger_state.Eval(context)
        c = self._contacts.Eval(context)
        q = (x[0:3], x[3:6])
        tips = [self._fingers[i].tip(q[i])[0] for i in range(2)]
        self._segment(self._path("lines", "t1t2"), tips[0], tips[1], t)
        points = []
        for i in range(2):
            f, lam, cx, cy, nx, ny = c[i * CONTACT_SIZE: i * CONTACT_SIZE + 6]
            p = np.array([cx, cy])
            n = np.array([nx, ny])
            points.append(p)
            touching = bool(np.all(np.isfinite(p)) and f > 0)
            path = self._path("contact_points", f"c{i + 1}")
            self._set_visible(path, touching, t)
            if touching:
                self._meshcat.SetTransform(path, RigidTransform([p[0], p[1], self._z]), t)
            # Force on the object from tip i: f along the inward normal n, λ along R(90°) n.
            force = f * n + lam * np.array([-n[1], n[0]]) if touching else np.zeros(2)
            self._arrow(self._path("contact_forces", f"tip{i + 1}"), p, force, t)
        both = all(np.all(np.isfinite(p)) for p in points) and \
            all(c[i * CONTACT_SIZE] > 0 for i in range(2))
        if both:
            self._segment(self._path("lines", "c1c2"), points[0], points[1], t)
        else:
            self._set_visible(self._path("lines", "c1c2"), False, t)


class ConeGauges(LeafSystem):
    """Per tip, the friction-cone margin from the contact_cone port (PlantPorts.contact_cone:
    per tip f_n, |f_t|, f_t.z_P, margin, slip): a bar below the tip's finger base in {P},
    growing along -y to GAUGE_LENGTH at margin 1 (capped at 1.5), blue while the tip sticks and
    red when it slips, inside a grey frame of length GAUGE_LENGTH; and the value of the tip's
    read-out slider (CONE_READOUTS, 0-1.5). Publishes with the context time at FPS, so the bars
    are in a recording (the sliders are live only)."""

    def __init__(self, meshcat: Meshcat, scenario: Scenario, prefix: str = PREFIX,
                 period: float = 1.0 / FPS):
        super().__init__()
        from .backends import CONE_SIZE

        self._meshcat, self._prefix, self._n = meshcat, prefix, CONE_SIZE
        self._x = (0.0, scenario.fingers.spacing)
        self._cone = self.DeclareVectorInputPort("contact_cone", 2 * CONE_SIZE)
        w = 2e-3
        for i in range(2):
            base = self._path(i)
            meshcat.SetObject(base + "/frame", Box(w * 1.6, GAUGE_LENGTH, w * 0.5),
                              GAUGE_FRAME_RGBA)
            meshcat.SetTransform(base + "/frame", RigidTransform([0.0, -GAUGE_LENGTH / 2, 0.0]))
            meshcat.SetObject(base + "/bar/unit", Box(w, 1.0, w), GAUGE_OK_RGBA)
            meshcat.SetTransform(base + "/bar/unit", RigidTransform([0.0, -0.5, 0.0]))
            meshcat.SetTransform(base, RigidTransform([self._x[i], -0.01, 0.0]))
            meshcat.DeleteSlider(CONE_READOUTS[i], strict=False)
            meshcat.AddSlider(CONE_READOUTS[i], 0.0, 1.5, 0.001, 0.0)
        self.DeclareInitializationPublishEvent(self._publish)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)

    def _path(self, i: int) -> str:
        return f"{self._prefix}/cone/tip{i + 1}"

    def _publish(self, context) -> None:
        t = context.get_time()
        c = self._cone.Eval(context)
        m = self._meshcat
        for i in range(2):
            margin, slip = c[i * self._n + 3], c[i * self._n + 4]
            touching = bool(np.isfinite(margin))
            value = float(min(margin, 1.5)) if touching else 0.0
            bar = self._path(i) + "/bar"
            m.SetProperty(bar, "visible", touching and value > 0, t)
            m.SetProperty(bar, "scale", [1.0, max(value, 1e-6) * GAUGE_LENGTH, 1.0], t)
            rgba = GAUGE_SLIP_RGBA if touching and slip > 0.5 else GAUGE_OK_RGBA
            m.SetProperty(bar + "/unit", "color",
                          [rgba.r(), rgba.g(), rgba.b(), rgba.a()], t)
            m.SetSliderValue(CONE_READOUTS[i], value)


@dataclass
class Visualization:
    """What add_visualization added; keeps what recording and the view need.

    Attributes:
        meshcat: the Meshcat.
        scene: the PinchScene (lines, contact points and forces).
        illustration, proximity: MeshcatVisualizers of the backend's SceneGraph (None for a
            backend without one).
        contact_forces: Drake's ContactVisualizer (backends that are a MultibodyPlant), else
            None.
    """

    meshcat: Meshcat
    scene: PinchScene
    illustration: MeshcatVisualizer | None = None
    proximity: MeshcatVisualizer | None = None
    contact_forces: object = None
    contact_forces_prefix: str = "contact_forces"
    cone: ConeGauges | None = None

    def start_recording(self) -> None:
        """Records every visualizer's publishes from now on (one Meshcat recording, FPS)."""
        self.meshcat.DeleteRecording()
        self.meshcat.StartRecording(frames_per_second=FPS,
                                    set_visualizations_while_recording=True)

    def publish_recording(self) -> None:
        """Stops recording and sends the animation to Meshcat (a play slider in the browser)."""
        self.meshcat.StopRecording()
        self.meshcat.PublishRecording()

    def static_html(self) -> str:
        """Standalone HTML of the scene and its recording (publish_recording first)."""
        return self.meshcat.StaticHtml()

    def write_html(self, path) -> Path:
        """publish_recording + static_html to `path`; returns the path."""
        self.publish_recording()
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.static_html(), encoding="utf-8")
        return path


def add_visualization(builder, handles: PlantPorts, scenario: Scenario,
                      meshcat: Meshcat) -> Visualization:
    """Adds the Meshcat visualizers for this backend to `builder` (see the module docstring).

    Returns:
        the Visualization (sim.build_diagram stores it as PinchDiagram.visualization).
    """
    s = scenario
    vis = Visualization(meshcat=meshcat, scene=None)
    sg = handles.scene_graph
    if sg is not None:
        vis.illustration = MeshcatVisualizer.AddToBuilder(
            builder, sg, meshcat, MeshcatVisualizerParams(
                role=Role.kIllustration, prefix="visualizer", publish_period=1.0 / FPS))
        vis.proximity = MeshcatVisualizer.AddToBuilder(
            builder, sg, meshcat, MeshcatVisualizerParams(
                role=Role.kProximity, prefix="proximity", publish_period=1.0 / FPS,
                visible_by_default=False))
        if handles.plant is not None:
            from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams

            vis.contact_forces = ContactVisualizer.AddToBuilder(
                builder, handles.plant, meshcat, ContactVisualizerParams(
                    publish_period=1.0 / FPS, prefix=vis.contact_forces_prefix,
                    newtons_per_meter=NEWTONS_PER_METER, newton_meters_per_meter=0.4,
                    radius=4e-4, force_threshold=FORCE_THRESHOLD, moment_threshold=1e-4))
    scene = builder.AddSystem(PinchScene(meshcat, s))
    scene.set_name("pinch_scene")
    builder.Connect(handles.finger_state, scene.GetInputPort("finger_state"))
    builder.Connect(handles.object_state, scene.GetInputPort("object_state"))
    builder.Connect(handles.contacts, scene.GetInputPort("contacts"))
    vis.scene = scene
    if handles.contact_cone is not None:  # a 3-D plant's friction cone per tip
        vis.cone = builder.AddSystem(ConeGauges(meshcat, s))
        vis.cone.set_name("cone_gauges")
        builder.Connect(handles.contact_cone, vis.cone.GetInputPort("contact_cone"))
    if handles.plane_pose is not None:  # a 3-D plant: the overlays are drawn in {P}
        meshcat.SetTransform(f"/drake/{PREFIX}", handles.plane_pose)
    set_camera(meshcat, s, handles.plane_pose)
    return vis


def write_replay(result, path, meshcat: Meshcat | None = None) -> Path:
    """Writes a planar run's Result to `path` as the standalone HTML recording a live run
    writes (sim.simulate's html): the geometry-only drawing of its bodies
    (drake_pinch.backends.drawing) posed from the Result's finger_state and object_state, and
    PinchScene from its contacts, between samples by linear interpolation, recorded at FPS.
    For a run that has no diagram to record (a backend's own harness, Backend.runner).
    Returns the path."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from .backends.drawing import add_drawing

    meshcat = start_meshcat() if meshcat is None else meshcat
    t = np.asarray(result.t, float)
    if len(t) < 2:  # a hold needs two breaks
        t = np.array([t[0], t[0] + 1e-6]) if len(t) else np.array([0.0, 1e-6])
    builder = DiagramBuilder()

    def source(data):
        data = np.atleast_2d(data)
        data = np.vstack([data, data[-1:]]) if len(data) < len(t) else data
        system = builder.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(
            t, np.nan_to_num(data[:len(t)]).T)))
        return system.get_output_port()

    fs, xo = source(result.finger_state), source(result.object_state)
    contacts = source(result.contacts)
    drawing = add_drawing(builder, result.scenario, fs, xo)
    vis = add_visualization(builder, PlantPorts(None, fs, xo, contacts,
                                                scene_graph=drawing.scene_graph),
                            result.scenario, meshcat)
    simulator = Simulator(builder.Build())
    vis.start_recording()
    simulator.Initialize()
    simulator.AdvanceTo(float(t[-1]))
    return vis.write_html(path)


__all__ = ["start_meshcat", "add_visualization", "Visualization", "PinchScene", "ConeGauges",
           "set_camera", "write_replay"]
