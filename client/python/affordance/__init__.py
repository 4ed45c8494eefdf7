"""Python client of the affordance service (affordd).

    import affordance
    client = affordance.connect("127.0.0.1:50051")
    print(client.models())
    answer = client.recognize(depth_mm, affordance.Intrinsics(525, 525, 319.5, 239.5))
    for obj in answer.objects:
        print(obj.model, obj.camera_from_object, obj.affordances["containment"].state)

The gRPC stubs are generated at build time into build/python/affordance/v1 (protoc and
grpc_python_plugin); run with PYTHONPATH=build/python.
"""

from affordance.client import AffordanceError, Client, connect
from affordance.frames import Intrinsics, encode_png
from affordance.types import (
    AFFORDANCES,
    AffordanceAnswer,
    ModelSummary,
    Plane,
    Recognition,
    RecognizedObject,
    UnknownObject,
)

__all__ = [
    "AFFORDANCES",
    "AffordanceAnswer",
    "AffordanceError",
    "Client",
    "Intrinsics",
    "ModelSummary",
    "Plane",
    "Recognition",
    "RecognizedObject",
    "UnknownObject",
    "connect",
    "encode_png",
]
