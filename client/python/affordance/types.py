"""Plain dataclasses for the service's answers (no protobuf objects leak out)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np

from affordance.v1 import affordance_pb2 as pb

# The six object-level affordances, in the API's enum order, by their names here.
AFFORDANCES = ("rollable", "containment", "liquid_containment", "unstable", "stackable_onto",
               "sittable")


def _affordance_name(value: int) -> str:
    return pb.Affordance.Name(value).lower()


def _state_name(value: int) -> str:
    return pb.AffordanceState.Name(value).lower()


def _source_name(value: int) -> str:
    return pb.AffordanceSource.Name(value).lower()


def matrix(transform: pb.Transform) -> np.ndarray:
    """A 4x4 numpy matrix from the API's row-major Transform (identity when unset)."""
    if len(transform.m) != 16:
        return np.eye(4)
    return np.array(transform.m, dtype=float).reshape(4, 4)


def _vec(v: pb.Vec3) -> np.ndarray:
    return np.array([v.x, v.y, v.z], dtype=float)


@dataclass
class Plane:
    """n . p + offset_m = 0 in the camera frame; n points towards the camera."""

    normal: np.ndarray
    offset_m: float

    @staticmethod
    def from_proto(plane: pb.Plane) -> "Plane":
        return Plane(_vec(plane.normal), plane.offset_m)


@dataclass
class AffordanceAnswer:
    """One affordance of an object in its current pose.

    state: "available" (usable now), "hidden" (the object has it in another stable pose: turn
    it with `reorientation`) or "absent". source: "label", "predicted" or "computed".
    """

    name: str
    state: str
    source: str
    confidence: float
    reorientation: Optional[np.ndarray] = None  # 4x4, camera frame, for hidden ones
    target_stable_pose: int = -1
    reorientation_angle_rad: float = 0.0

    @staticmethod
    def from_proto(a: pb.ObjectAffordance) -> "AffordanceAnswer":
        hidden = a.value.state == pb.HIDDEN and len(a.reorientation.m) == 16
        return AffordanceAnswer(
            name=_affordance_name(a.value.affordance),
            state=_state_name(a.value.state),
            source=_source_name(a.value.source),
            confidence=a.value.confidence,
            reorientation=matrix(a.reorientation) if hidden else None,
            target_stable_pose=a.target_stable_pose,
            reorientation_angle_rad=a.reorientation_angle_rad)


@dataclass
class RecognizedObject:
    """A registered model found in the frame, with its 6DoF pose and resting pose."""

    model: str
    model_id: int
    camera_from_object: np.ndarray  # 4x4, metres
    score: float                    # verification F-score
    confidence: float               # calibrated probability that model and stable pose are right
    has_stable_pose: bool
    stable_pose: int
    affordances: Dict[str, AffordanceAnswer]
    rmse_m: float
    cluster_points: int
    support_plane: Optional[Plane]
    # Share of its seen surface with the model's colour, where the frame had a colour image and
    # the model's mesh colours; None where not compared.
    colour_agreement: Optional[float] = None

    @staticmethod
    def from_proto(o: pb.RecognizedObject) -> "RecognizedObject":
        answers = [AffordanceAnswer.from_proto(a) for a in o.affordances]
        return RecognizedObject(
            model=o.model, model_id=o.model_id, camera_from_object=matrix(o.camera_from_object),
            score=o.score, confidence=o.confidence, has_stable_pose=o.has_stable_pose,
            stable_pose=o.stable_pose, affordances={a.name: a for a in answers}, rmse_m=o.rmse_m,
            cluster_points=o.cluster_points,
            support_plane=Plane.from_proto(o.support_plane) if o.HasField("support_plane") else None,
            colour_agreement=o.colour.agreement if o.HasField("colour") else None)

    def available(self) -> List[str]:
        return [name for name, a in self.affordances.items() if a.state == "available"]

    def hidden(self) -> List[str]:
        return [name for name, a in self.affordances.items() if a.state == "hidden"]


@dataclass
class UnknownObject:
    """Something on a support that no model explains: its shape is all that is known."""

    centre: np.ndarray
    axes: np.ndarray       # 3 x 3, rows: the longer horizontal axis, the other, up
    extents_m: np.ndarray  # full side lengths along the axes
    height_m: float
    pixel_box: Tuple[int, int, int, int]  # x_min, y_min, x_max, y_max (inclusive)
    cluster_points: int
    resembled_model: str
    resembled_score: float
    resembled_confidence: float
    reason: str
    # What its visible shape affords as it stands (source "estimated"), by name.
    affordances: Dict[str, AffordanceAnswer] = field(default_factory=dict)
    # The resembled model's colour check (RecognizedObject.colour_agreement), where measured.
    resembled_colour_agreement: Optional[float] = None

    @staticmethod
    def from_proto(u: pb.UnknownObject) -> "UnknownObject":
        axes = np.array([_vec(a) for a in u.box.axes]) if len(u.box.axes) == 3 else np.eye(3)
        return UnknownObject(
            centre=_vec(u.box.centre), axes=axes, extents_m=_vec(u.box.extents_m),
            height_m=u.height_m,
            pixel_box=(u.pixel_box.x_min, u.pixel_box.y_min, u.pixel_box.x_max, u.pixel_box.y_max),
            cluster_points=u.cluster_points, resembled_model=u.resembled_model,
            resembled_score=u.resembled_score, resembled_confidence=u.resembled_confidence,
            reason=u.reason,
            affordances={_affordance_name(v.affordance): AffordanceAnswer(
                name=_affordance_name(v.affordance), state=_state_name(v.state),
                source=_source_name(v.source), confidence=v.confidence) for v in u.affordances},
            resembled_colour_agreement=(u.resembled_colour.agreement
                                        if u.HasField("resembled_colour") else None))


@dataclass
class Recognition:
    """The answer for one frame."""

    frame_id: int
    objects: List[RecognizedObject]
    unknown_objects: List[UnknownObject]
    support_plane: Optional[Plane]  # None when no dominant plane was found
    classifier_version: int
    clusters: int
    models_without_views: List[str]
    timings_ms: Dict[str, float]
    depth_noise_at_1m_m: float
    overlay_png: bytes = b""
    part_labels_png: bytes = b""

    @staticmethod
    def from_proto(r: pb.RecognizeResponse) -> "Recognition":
        t = r.timings
        return Recognition(
            frame_id=r.frame_id,
            objects=[RecognizedObject.from_proto(o) for o in r.objects],
            unknown_objects=[UnknownObject.from_proto(u) for u in r.unknown_objects],
            support_plane=Plane.from_proto(r.support_plane) if r.HasField("support_plane") else None,
            classifier_version=r.classifier_version, clusters=r.clusters,
            models_without_views=list(r.models_without_views),
            timings_ms={"decode": t.decode_ms, "segment": t.segment_ms,
                        "recognize": t.recognize_ms, "affordances": t.affordances_ms,
                        "total": t.total_ms},
            depth_noise_at_1m_m=r.depth_noise_at_1m_m,
            overlay_png=r.overlay_png, part_labels_png=r.part_labels_png)


@dataclass
class ModelSummary:
    name: str
    id: int
    category: str
    vertex_count: int
    face_count: int
    stable_pose_count: int
    has_part_labels: bool
    recognition_views: str  # "ready", "pending", "failed: ...", "off"
    created_at: str

    @staticmethod
    def from_proto(s: pb.ModelSummary) -> "ModelSummary":
        return ModelSummary(name=s.name, id=s.id, category=s.category, vertex_count=s.vertex_count,
                            face_count=s.face_count, stable_pose_count=s.stable_pose_count,
                            has_part_labels=s.has_part_labels,
                            recognition_views=s.recognition_views, created_at=s.created_at)


@dataclass
class StablePose:
    """A resting pose of a model on a table, and what the model affords resting so."""

    index: int
    up: np.ndarray               # model frame, pointing away from the table
    probability: float           # share of random drops that settle here
    tipping_angle_rad: float
    table_from_model: np.ndarray  # 4x4
    affordances: Dict[str, AffordanceAnswer]

    @staticmethod
    def from_proto(p: pb.StablePose) -> "StablePose":
        answers = [AffordanceAnswer(name=_affordance_name(v.affordance), state=_state_name(v.state),
                                    source=_source_name(v.source), confidence=v.confidence)
                   for v in p.affordances]
        return StablePose(index=p.index, up=_vec(p.up), probability=p.probability,
                          tipping_angle_rad=p.tipping_angle_rad,
                          table_from_model=matrix(p.table_from_model),
                          affordances={a.name: a for a in answers})


@dataclass
class Model:
    """A registered model: its summary, stable poses and warnings."""

    summary: ModelSummary
    stable_poses: List[StablePose]
    warnings: List[str]
    classifier_version: int

    @property
    def name(self) -> str:
        return self.summary.name

    @staticmethod
    def from_proto(m: pb.Model) -> "Model":
        summary = ModelSummary.from_proto(m.summary)
        summary.recognition_views = m.recognition_views or summary.recognition_views
        return Model(summary=summary,
                     stable_poses=[StablePose.from_proto(p) for p in m.stable_poses],
                     warnings=list(m.warnings), classifier_version=m.classifier_version)


@dataclass
class Frame:
    """One frame of a stream (Client.recognize_stream)."""

    depth: np.ndarray
    intrinsics: object
    rgb: Optional[np.ndarray] = None
    depth_units_per_m: float = 1000.0
    frame_id: Optional[int] = None
