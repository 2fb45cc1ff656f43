"""Geometry for backends that are not a MultibodyPlant: a SceneGraph that Meshcat draws.

:func:`add_drawing` parses the same SDFormat the hydroelastic backend loads
(``models.model_sources``: the fingers welded at x = 0 and x = d, the object on a PlanarJoint) into
a MultibodyPlant that is only a geometry source: it is finalized but never added to the builder,
so it adds no state and computes no dynamics. A :class:`PinchPositions` system maps the backend's
finger_state (12) and object_state (6) ports to that plant's generalized positions, and Drake's
``MultibodyPositionToGeometryPose`` turns them into the SceneGraph's frame poses (the idiom of
RussTedrake/manipulation's hardware-station interface, for bodies a station does not simulate).
The MeshcatVisualizer then draws the same bodies, colours and sizes on every backend.

The drawing's copy of the SDFormat leaves out the ``drake:compliant_hydroelastic`` /
``drake:rigid_hydroelastic`` tags: SceneGraph would build the tips' tetrahedral meshes for them
(~0.4 s per finger), which only a hydroelastic contact model needs. The proximity geometry (the
hidden ``/drake/proximity`` layer) is then the collision spheres and the object's shape.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import PlanarJoint
from pydrake.systems.framework import LeafSystem
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from ..models import MODELS_DIR, PACKAGE, model_sources


@dataclass
class Drawing:
    """What add_drawing added.

    Attributes:
        scene_graph: the SceneGraph (PlantPorts.scene_graph).
        plant: the geometry-only MultibodyPlant (not a system of the diagram).
        positions: the PinchPositions system.
        to_pose: the MultibodyPositionToGeometryPose system.
    """

    scene_graph: SceneGraph
    plant: MultibodyPlant
    positions: LeafSystem
    to_pose: MultibodyPositionToGeometryPose


def load_pinch_models(plant: MultibodyPlant, scenario, hydroelastic: bool = True):
    """Adds the two fingers (welded at x = 0 and x = fingers.spacing) and the object (on the
    PlanarJoint "object_planar") of `scenario` to an unfinalized `plant`.

    Args:
        hydroelastic: keep the models' hydroelastic contact properties; False leaves the
            compliance tags out (geometry for drawing only, module docstring).

    Returns:
        (finger model instances, the object's PlanarJoint).
    """
    s = scenario
    sources = model_sources(s)
    fingers = []
    for i, x in enumerate((0.0, s.fingers.spacing)):
        (inst,) = _load(plant, sources["finger"], f"finger{i + 1}", hydroelastic)
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", inst),
                         RigidTransform([x, 0.0, 0.0]))
        fingers.append(inst)
    (obj_inst,) = _load(plant, sources["object"], "", hydroelastic)
    obj_body = plant.GetBodyByName("object", obj_inst)
    planar = plant.AddJoint(PlanarJoint("object_planar", plant.world_frame(),
                                        obj_body.body_frame(), damping=[0.0, 0.0, 0.0]))
    return fingers, planar


def _load(plant, source: str, prefix: str, hydroelastic: bool = True):
    parser = Parser(plant, prefix) if prefix else Parser(plant)
    parser.package_map().Add(PACKAGE, str(MODELS_DIR))
    if hydroelastic:
        if source.startswith("package://"):
            return parser.AddModels(url=source)
        return parser.AddModels(file_name=source)
    package = f"package://{PACKAGE}/"
    path = MODELS_DIR / source[len(package):] if source.startswith(package) else Path(source)
    text = re.sub(r"<drake:(compliant|rigid)_hydroelastic\s*/>", "", path.read_text())
    # Parsed from a string, a relative mesh URI needs its folder.
    text = re.sub(r"<uri>([^:<]+)</uri>",
                  lambda m: f"<uri>file://{(path.parent / m.group(1)).resolve()}</uri>", text)
    return parser.AddModelsFromString(text, "sdf")


class PinchPositions(LeafSystem):
    """finger_state (12) and object_state (6) → the positions of a plant built by
    :func:`load_pinch_models` (output "position", plant.num_positions())."""

    def __init__(self, plant: MultibodyPlant, fingers, planar: PlanarJoint):
        super().__init__()
        joints = [plant.GetJointByName(f"joint{j}", m) for m in fingers for j in (1, 2, 3)]
        self._nq = plant.num_positions()
        self._finger_idx = np.array([j.position_start() for j in joints], dtype=int)
        p0 = planar.position_start()
        self._object_idx = np.arange(p0, p0 + 3)
        self._finger = self.DeclareVectorInputPort("finger_state", 12)
        self._object = self.DeclareVectorInputPort("object_state", 6)
        self.DeclareVectorOutputPort("position", self._nq, self._calc)

    def _calc(self, context, output) -> None:
        q = np.zeros(self._nq)
        q[self._finger_idx] = self._finger.Eval(context)[:6]
        q[self._object_idx] = self._object.Eval(context)[:3]
        output.SetFromVector(q)


def add_drawing(builder, scenario, finger_state, object_state) -> Drawing:
    """Adds a SceneGraph posed from `finger_state` and `object_state` (output ports in
    `builder`) to `builder` (module docstring). Adds no state to the diagram."""
    scene_graph = builder.AddSystem(SceneGraph())
    scene_graph.set_name("scene_graph")
    plant = MultibodyPlant(time_step=0.0)
    plant.set_name("drawing_plant")
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    fingers, planar = load_pinch_models(plant, scenario, hydroelastic=False)
    plant.Finalize()
    positions = builder.AddSystem(PinchPositions(plant, fingers, planar))
    positions.set_name("drawing_positions")
    to_pose = builder.AddSystem(MultibodyPositionToGeometryPose(plant))
    to_pose.set_name("drawing_to_pose")
    builder.Connect(finger_state, positions.GetInputPort("finger_state"))
    builder.Connect(object_state, positions.GetInputPort("object_state"))
    builder.Connect(positions.get_output_port(), to_pose.get_input_port())
    builder.Connect(to_pose.get_output_port(),
                    scene_graph.get_source_pose_port(plant.get_source_id()))
    return Drawing(scene_graph, plant, positions, to_pose)


__all__ = ["add_drawing", "Drawing", "PinchPositions", "load_pinch_models"]
