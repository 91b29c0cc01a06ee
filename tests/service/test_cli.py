"""``saml serve`` flags and SAML_* environment variables."""

from __future__ import annotations

import pytest

from service.cli import build_parser, main, serve_settings
from service.settings import ServiceSettings


def settings_of(argv: list[str]) -> ServiceSettings:
    return serve_settings(build_parser().parse_args(["serve", *argv]))


def test_serve_is_added_to_the_model_commands():
    parser = build_parser()
    sub = next(a for a in parser._actions if hasattr(a, "choices") and isinstance(a.choices, dict))
    assert {"serve", "train", "evaluate", "simulate", "data"} <= set(sub.choices)


def test_flags_become_settings(tmp_path):
    s = settings_of(["--model", str(tmp_path / "m.onnx"), "--http-port", "9000", "--grpc-port", "9001",
                     "--host", "0.0.0.0", "--max-agents", "12", "--grace-period", "3", "--workers", "2",
                     "--intra-op-threads", "1", "--on-model-error", "not_ready", "--mc", "--log-level", "debug"])
    assert s.model == tmp_path / "m.onnx" and s.resolved_backend() == "onnx"
    assert (s.http_port, s.grpc_port, s.host) == (9000, 9001, "0.0.0.0")
    assert s.max_agents == 12 and s.grace_period_s == 3 and s.workers == 2 and s.resolved_intra_op_threads() == 1
    assert s.on_model_error == "not_ready" and s.mc is True and s.log_level == "debug"


def test_env_is_read_and_flags_win(monkeypatch, tmp_path):
    monkeypatch.setenv("SAML_HTTP_PORT", "8100")
    monkeypatch.setenv("SAML_MAX_LANES", "7")
    monkeypatch.setenv("SAML_TAIL_THRESHOLDS", '{"big": 5, "small": 1}')
    monkeypatch.setenv("SAML_CHECKPOINT", str(tmp_path / "a.pt"))
    s = settings_of(["--http-port", "8200"])
    assert s.http_port == 8200 and s.max_lanes == 7
    assert list(s.tail_thresholds) == ["small", "big"]  # sorted by threshold
    assert s.checkpoint == tmp_path / "a.pt" and s.resolved_backend() == "torch"
    s = settings_of(["--model", str(tmp_path / "b.ts")])  # a flag's model replaces the env's checkpoint
    assert s.checkpoint is None and s.resolved_backend() == "torchscript"


def test_bad_settings_exit_2_naming_the_setting(monkeypatch, capsys):
    monkeypatch.setenv("SAML_WORKERS", "0")
    assert main(["serve"]) == 2
    assert "workers" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        build_parser().parse_args(["serve", "--backend", "tensorflow"])


def test_checkpoint_and_model_are_exclusive(tmp_path):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["serve", "--checkpoint", "a.pt", "--model", "b.onnx"])
    with pytest.raises(ValueError, match="either checkpoint or model"):
        ServiceSettings(checkpoint=tmp_path / "a.pt", model=tmp_path / "b.onnx")


def test_console_script_points_here():
    import tomllib
    from pathlib import Path

    pyproject = tomllib.loads((Path(__file__).resolve().parents[2] / "pyproject.toml").read_text())
    assert pyproject["project"]["scripts"]["saml"] == "service.cli:main"
