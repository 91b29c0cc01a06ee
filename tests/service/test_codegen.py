"""The checked-in gRPC code matches proto/saml/v1/*.proto."""

from __future__ import annotations

from pathlib import Path

import pytest

from service import codegen
from service._proto import forecaster_pb2

pytest.importorskip("grpc_tools", reason="grpcio-tools (dev dependency) regenerates the code")


def test_checked_in_code_is_current():
    assert codegen.stale_reason() is None


def test_regenerated_code_is_byte_identical(tmp_path: Path):
    written = codegen.generate(out_dir=tmp_path)
    for path in written:
        if path.name == codegen.STAMP_FILE:
            continue
        assert path.read_bytes() == (codegen.OUT_DIR / path.name).read_bytes(), path.name


def test_descriptor_matches_the_proto(tmp_path: Path):
    from google.protobuf import descriptor_pb2
    from grpc_tools import protoc

    out = tmp_path / "set.pb"
    assert protoc.main(["protoc", f"-I{codegen.PROTO_ROOT}", f"--descriptor_set_out={out}",
                        str(codegen.PROTO_ROOT / "saml/v1/forecaster.proto")]) == 0
    fds = descriptor_pb2.FileDescriptorSet.FromString(out.read_bytes())
    [from_proto] = fds.file

    def clear_json_names(messages):  # protoc adds json_name to descriptor sets, not to gencode
        for m in messages:
            for f in m.field:
                f.ClearField("json_name")
            clear_json_names(m.nested_type)

    clear_json_names(from_proto.message_type)
    embedded = descriptor_pb2.FileDescriptorProto.FromString(forecaster_pb2.DESCRIPTOR.serialized_pb)
    assert from_proto == embedded
    assert forecaster_pb2.DESCRIPTOR.package == "saml.v1"
    service = forecaster_pb2.DESCRIPTOR.services_by_name["MotionForecaster"]
    assert [m.name for m in service.methods] == ["Predict", "StreamPredict"]


def test_a_changed_proto_is_stale(tmp_path: Path):
    proto_root = tmp_path / "proto"
    for rel in codegen.PROTO_FILES:
        (proto_root / rel).parent.mkdir(parents=True, exist_ok=True)
        (proto_root / rel).write_text((codegen.PROTO_ROOT / rel).read_text())
    src = (codegen.PROTO_ROOT / "saml/v1/forecaster.proto").read_text()
    out = tmp_path / "gen"
    assert codegen.stale_reason(out, proto_root).endswith("is missing")
    codegen.generate(out, proto_root)
    assert codegen.stale_reason(out, proto_root) is None
    (proto_root / "saml/v1/forecaster.proto").write_text(src + "\n// changed\n")
    assert "does not match the sha256" in codegen.stale_reason(out, proto_root)
    assert "from service._proto import forecaster_pb2" in (out / "forecaster_pb2_grpc.py").read_text()
    assert "from service._proto import grpc_predict_v2_pb2" in (out / "grpc_predict_v2_pb2_grpc.py").read_text()
