"""The client: one gRPC channel to affordd, its two services and health checking."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Iterable, Iterator, List, Optional, Sequence

import grpc
import numpy as np

from affordance.frames import depth_frame
from affordance.health.v1 import health_pb2, health_pb2_grpc
from affordance.reflection.v1alpha import reflection_pb2, reflection_pb2_grpc
from affordance.types import Frame, Model, ModelSummary, Recognition
from affordance.v1 import affordance_pb2 as pb
from affordance.v1 import affordance_pb2_grpc as pb_grpc

_CHUNK_BYTES = 1 << 20
_UP_AXES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")


class AffordanceError(Exception):
    """A call the service refused or could not answer: `code` is the grpc.StatusCode."""

    def __init__(self, method: str, code: grpc.StatusCode, details: str):
        super().__init__(f"{method}: {code.name}: {details}")
        self.method = method
        self.code = code
        self.details = details


def _read_token(token: Optional[str], token_file: Optional[str]) -> Optional[str]:
    if token is not None:
        return token.strip() or None
    if token_file is not None:
        return Path(token_file).read_text().strip() or None
    return os.environ.get("AFFORD_TOKEN", "").strip() or None


# Calls that only read are retried on UNAVAILABLE (a replica going away behind a balancer, a
# connection dropped on Wi-Fi) by gRPC's own retry policy; calls that write never are.
_READS = {"affordance.v1.Perception": ["Recognize", "RenderLabels", "RefinePose"],
          "affordance.v1.ModelAdmin": ["ListModels", "GetModel", "GetModelMesh", "RenderModel",
                                       "GetJob", "ListJobs", "ListClassifierVersions",
                                       "GetClassifierVersion"],
          "affordance.v1.Replication": ["GetServerStatus"],
          "grpc.health.v1.Health": ["Check"]}
_RETRY_READS = json.dumps({"methodConfig": [{
    "name": [{"service": service, "method": method}
             for service, methods in _READS.items() for method in methods],
    "retryPolicy": {"maxAttempts": 3, "initialBackoff": "0.05s", "maxBackoff": "0.5s",
                    "backoffMultiplier": 2, "retryableStatusCodes": ["UNAVAILABLE"]}}]})


def connect(address: str = "127.0.0.1:50051", *, token: Optional[str] = None,
            token_file: Optional[str] = None, tls_ca: Optional[str] = None,
            tls_cert: Optional[str] = None, tls_key: Optional[str] = None,
            max_message_mb: int = 64, keepalive_s: int = 30) -> "Client":
    """A client of the affordd at `address` (HOST:PORT).

    The bearer token comes from `token`, else `token_file`, else $AFFORD_TOKEN (as the CLIs).
    `tls_ca` (PEM file) turns on TLS; `tls_cert` and `tls_key` add a client certificate for
    mutual TLS. Connecting is lazy: the first call reaches the server. Calls that only read
    (recognition, model reads, health) are retried up to twice on UNAVAILABLE.
    """
    options = [("grpc.max_receive_message_length", max_message_mb << 20),
               ("grpc.max_send_message_length", max_message_mb << 20),
               ("grpc.enable_retries", 1), ("grpc.service_config", _RETRY_READS),
               # A frame must be kept whole to be sent again.
               ("grpc.per_rpc_retry_buffer_size", max_message_mb << 20)]
    if keepalive_s > 0:
        options += [("grpc.keepalive_time_ms", keepalive_s * 1000),
                    ("grpc.keepalive_timeout_ms", keepalive_s * 500)]
    if tls_ca is not None:
        read = lambda path: Path(path).read_bytes() if path else None  # noqa: E731
        if (tls_cert is None) != (tls_key is None):
            raise ValueError("mutual TLS needs both tls_cert and tls_key")
        credentials = grpc.ssl_channel_credentials(read(tls_ca), read(tls_key), read(tls_cert))
        channel = grpc.secure_channel(address, credentials, options)
    else:
        if tls_cert is not None or tls_key is not None:
            raise ValueError("a client certificate needs TLS: give tls_ca too")
        channel = grpc.insecure_channel(address, options)
    return Client(channel, _read_token(token, token_file))


class Client:
    """Calls of the affordance service. Every method raises AffordanceError when refused."""

    def __init__(self, channel: grpc.Channel, token: Optional[str] = None):
        self._channel = channel
        self._metadata = (("authorization", f"Bearer {token}"),) if token else ()
        self._admin = pb_grpc.ModelAdminStub(channel)
        self._perception = pb_grpc.PerceptionStub(channel)
        self._health = health_pb2_grpc.HealthStub(channel)
        self._replication = pb_grpc.ReplicationStub(channel)

    def close(self) -> None:
        self._channel.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _call(self, method: str, function, request, timeout: Optional[float]):
        try:
            return function(request, timeout=timeout, metadata=self._metadata)
        except grpc.RpcError as error:
            raise AffordanceError(method, error.code(), error.details()) from None

    # --- health -------------------------------------------------------------------------

    def health(self, timeout: float = 5.0) -> str:
        """"SERVING" or "NOT_SERVING" (grpc.health.v1, open to every caller)."""
        answer = self._call("Check", self._health.Check, health_pb2.HealthCheckRequest(), timeout)
        return health_pb2.HealthCheckResponse.ServingStatus.Name(answer.status)

    def server_status(self, timeout: float = 10.0) -> dict:
        """The server's role ("writer" or "replica"), the snapshot version it serves or made
        last, its writer, its model count, whether it serves, when its copy was loaded."""
        answer = self._call("GetServerStatus", self._replication.GetServerStatus,
                            pb.GetServerStatusRequest(), timeout)
        return {"role": answer.role, "snapshot_version": answer.snapshot_version,
                "writer": answer.writer, "models": answer.models, "serving": answer.serving,
                "snapshot_loaded_at": answer.snapshot_loaded_at}

    def services(self, timeout: float = 10.0) -> List[str]:
        """The services the server offers, by server reflection (grpc.reflection.v1alpha)."""
        stub = reflection_pb2_grpc.ServerReflectionStub(self._channel)
        request = reflection_pb2.ServerReflectionRequest(list_services="")
        try:
            for answer in stub.ServerReflectionInfo(iter([request]), timeout=timeout,
                                                    metadata=self._metadata):
                return sorted(s.name for s in answer.list_services_response.service)
        except grpc.RpcError as error:
            raise AffordanceError("ServerReflectionInfo", error.code(), error.details()) from None
        return []

    # --- models -------------------------------------------------------------------------

    def models(self, category: str = "", timeout: Optional[float] = 30.0) -> List[str]:
        """The registered models' names (of one category, or all)."""
        return [m.name for m in self.model_summaries(category, timeout)]

    def model_summaries(self, category: str = "",
                        timeout: Optional[float] = 30.0) -> List[ModelSummary]:
        answer = self._call("ListModels", self._admin.ListModels,
                            pb.ListModelsRequest(category=category), timeout)
        return [ModelSummary.from_proto(m) for m in answer.models]

    def model(self, name: str, timeout: Optional[float] = 30.0) -> Model:
        """A model with its stable poses and what it affords in each."""
        return Model.from_proto(
            self._call("GetModel", self._admin.GetModel, pb.GetModelRequest(name=name), timeout))

    def add_model(self, path: str, *, name: Optional[str] = None, category: str = "",
                  scale_to_m: float = 1.0, up_axis: str = "+Z", replace: bool = False,
                  wait: bool = False, wait_timeout_s: float = 600.0,
                  timeout: Optional[float] = 900.0) -> Model:
        """Registers the mesh file at `path` (obj, ply, stl, off, glb, gltf).

        name defaults to the file's stem. With wait=True, returns once the model's recognition
        views are ready (TimeoutError after wait_timeout_s; AffordanceError if they failed).
        """
        path = Path(path)
        if up_axis not in _UP_AXES:
            raise ValueError(f"up_axis must be one of {', '.join(_UP_AXES)}")
        data = path.read_bytes()
        header = pb.MeshHeader(name=name or path.stem, category=category,
                               format=path.suffix.lstrip(".").lower(), scale_to_m=scale_to_m,
                               up_axis=up_axis, replace=replace, total_bytes=len(data))

        def requests():
            yield pb.AddModelRequest(header=header)
            for start in range(0, len(data), _CHUNK_BYTES):
                yield pb.AddModelRequest(chunk=data[start:start + _CHUNK_BYTES])

        answer = self._call("AddModel", self._admin.AddModel, requests(), timeout)
        model = Model.from_proto(answer.model)
        if wait:
            self.wait_for_views([model.name], wait_timeout_s)
            model = self.model(model.name)
        return model

    def delete_model(self, name: str, timeout: Optional[float] = 30.0) -> None:
        self._call("DeleteModel", self._admin.DeleteModel, pb.DeleteModelRequest(name=name),
                   timeout)

    def wait_for_views(self, names: Optional[Sequence[str]] = None,
                       timeout_s: float = 600.0, poll_s: float = 0.2) -> None:
        """Waits until the named models' (or all models') recognition views are no longer
        pending; AffordanceError (FAILED_PRECONDITION) if one failed."""
        deadline = time.monotonic() + timeout_s
        while True:
            summaries = self.model_summaries()
            watched = [s for s in summaries if names is None or s.name in names]
            failed = [s for s in watched if s.recognition_views.startswith("failed")]
            if failed:
                raise AffordanceError("ListModels", grpc.StatusCode.FAILED_PRECONDITION,
                                      f"recognition views of '{failed[0].name}' "
                                      f"{failed[0].recognition_views}")
            if all(s.recognition_views != "pending" for s in watched):
                return
            if time.monotonic() > deadline:
                pending = [s.name for s in watched if s.recognition_views == "pending"]
                raise TimeoutError(f"recognition views still pending after {timeout_s} s: "
                                   f"{', '.join(pending)}")
            time.sleep(poll_s)

    # --- recognition --------------------------------------------------------------------

    @staticmethod
    def recognize_request(depth: np.ndarray, intrinsics, rgb=None, *,
                          depth_units_per_m: float = 1000.0, models: Sequence[str] = (),
                          max_objects: int = 0, min_confidence: Optional[float] = None,
                          return_overlay: bool = False, return_part_labels: bool = False,
                          stacks_without_step: bool = False,
                          min_colour_agreement: Optional[float] = None,
                          convex_parts: bool = True,
                          frame_id: int = 0) -> pb.RecognizeRequest:
        """The RecognizeRequest that recognize() sends (for custom streams)."""
        options = pb.RecognizeOptions(models=list(models), max_objects=max_objects,
                                      return_overlay=return_overlay,
                                      return_part_labels=return_part_labels,
                                      stacks_without_step=stacks_without_step)
        if min_confidence is not None:
            options.min_confidence = min_confidence
        if min_colour_agreement is not None:
            options.min_colour_agreement = min_colour_agreement
        if not convex_parts:
            options.convex_parts = False
        return pb.RecognizeRequest(frame=depth_frame(depth, intrinsics, rgb, depth_units_per_m),
                                   options=options, frame_id=frame_id)

    def recognize(self, depth: np.ndarray, intrinsics, rgb=None, *,
                  depth_units_per_m: float = 1000.0, models: Sequence[str] = (),
                  max_objects: int = 0, min_confidence: Optional[float] = None,
                  return_overlay: bool = False, return_part_labels: bool = False,
                  stacks_without_step: bool = False,
                  min_colour_agreement: Optional[float] = None,
                  convex_parts: bool = True,
                  timeout: Optional[float] = 30.0) -> Recognition:
        """Recognises the objects in one depth frame.

        depth: H x W uint16 (value / depth_units_per_m metres) or float metres; intrinsics: an
        Intrinsics, a 3x3 camera matrix or (fx, fy, cx, cy); rgb: H x W x 3 uint8 RGB or PNG
        bytes. min_confidence: answers below it come back as unknown objects (server default 0.5).
        stacks_without_step: also look for objects stacked on one as wide (a can on the same
        can); slower on cluttered frames. min_colour_agreement: with rgb, an answer whose model's
        mesh has vertex colours must have them on this share of its seen surface (server default
        0.5; 0: no check), else it comes back as an unknown object. convex_parts: False does
        not cut unsure clusters at their concave creases into touching objects (faster on
        cluttered frames, fewer objects found).
        """
        request = self.recognize_request(
            depth, intrinsics, rgb, depth_units_per_m=depth_units_per_m, models=models,
            max_objects=max_objects, min_confidence=min_confidence,
            return_overlay=return_overlay, return_part_labels=return_part_labels,
            stacks_without_step=stacks_without_step, min_colour_agreement=min_colour_agreement,
            convex_parts=convex_parts)
        return self.recognize_proto(request, timeout)

    def recognize_proto(self, request: pb.RecognizeRequest,
                        timeout: Optional[float] = 30.0) -> Recognition:
        """Sends a prepared RecognizeRequest (affordance.ros.request_from_ros makes one)."""
        return Recognition.from_proto(
            self._call("Recognize", self._perception.Recognize, request, timeout))

    def recognize_stream(self, frames: Iterable, *, models: Sequence[str] = (),
                         max_objects: int = 0, min_confidence: Optional[float] = None,
                         return_overlay: bool = False, stacks_without_step: bool = False,
                         min_colour_agreement: Optional[float] = None,
                         convex_parts: bool = True,
                         timeout: Optional[float] = None) -> Iterator[Recognition]:
        """Recognises a sequence of frames over one streaming call, answers in order.

        frames: Frame objects, RecognizeRequest messages, or (depth, intrinsics[, rgb]) tuples.
        A frame without a frame_id gets its position in the sequence.
        """
        def requests():
            for position, item in enumerate(frames):
                if isinstance(item, pb.RecognizeRequest):
                    yield item
                    continue
                if not isinstance(item, Frame):
                    item = Frame(*item)
                yield self.recognize_request(
                    item.depth, item.intrinsics, item.rgb,
                    depth_units_per_m=item.depth_units_per_m, models=models,
                    max_objects=max_objects, min_confidence=min_confidence,
                    return_overlay=return_overlay, stacks_without_step=stacks_without_step,
                    min_colour_agreement=min_colour_agreement, convex_parts=convex_parts,
                    frame_id=position if item.frame_id is None else item.frame_id)

        try:
            for answer in self._perception.RecognizeStream(requests(), timeout=timeout,
                                                           metadata=self._metadata):
                yield Recognition.from_proto(answer)
        except grpc.RpcError as error:
            raise AffordanceError("RecognizeStream", error.code(), error.details()) from None
