"""``saml serve`` flags and SAML_* environment variables."""

from __future__ import annotations

import pytest

from service.cli import SERVE_FLAGS, build_parser, main, serve_settings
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


@pytest.mark.parametrize(("flag", "value", "env", "env_value", "field", "from_flag", "from_env"), [
    ("--retry-after", "7", "SAML_RETRY_AFTER_S", "3", "retry_after_s", 7, 3),
    ("--max-speed", "55.5", "SAML_MAX_SPEED", "80", "max_speed", 55.5, 80.0),
    ("--stream-max-backlog", "2", "SAML_STREAM_MAX_BACKLOG", "5", "stream_max_backlog", 2, 5),
])
def test_retry_speed_and_backlog_flags_reach_the_settings(monkeypatch, flag, value, env, env_value, field,
                                                         from_flag, from_env):
    assert getattr(settings_of([flag, value]), field) == from_flag
    monkeypatch.setenv(env, env_value)
    assert getattr(settings_of([]), field) == from_env  # no flag: the environment's
    assert getattr(settings_of([flag, value]), field) == from_flag  # the flag wins


def test_stream_backlog_unset_answers_every_frame_and_bad_values_exit_2(monkeypatch, capsys):
    assert settings_of([]).stream_max_backlog is None  # unset: all frames are answered in order
    assert (settings_of([]).retry_after_s, settings_of([]).max_speed) == (1, 200.0)
    for argv, field in ((["--retry-after", "0"], "retry_after_s"), (["--max-speed", "0"], "max_speed"),
                        (["--stream-max-backlog", "-1"], "stream_max_backlog")):
        assert main(["serve", *argv]) == 2
        assert field in capsys.readouterr().err


# settings read from the environment only (no flag); a new field must get a flag or be listed here
ENV_ONLY = {"max_id_length", "stream_history_slack_s", "stream_max_points_per_agent", "tail_thresholds",
            "tail_events_max_request_bytes", "reuse_port", "gc_freeze"}


def test_serve_flags_map_parser_dests_to_settings_fields():
    parser = build_parser()
    sub = next(a for a in parser._actions if hasattr(a, "choices") and isinstance(a.choices, dict))
    serve = sub.choices["serve"]
    dests = {a.dest for a in serve._actions} - {"help", "func"}
    assert set(SERVE_FLAGS) == dests  # every flag is mapped, and every mapped dest is a flag
    fields = set(ServiceSettings.model_fields)
    assert set(SERVE_FLAGS.values()) <= fields
    assert fields - set(SERVE_FLAGS.values()) == ENV_ONLY


def test_bad_settings_exit_2_naming_the_setting(monkeypatch, capsys):
    monkeypatch.setenv("SAML_WORKERS", "-1")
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


def test_saml_bench_without_the_bench_package_says_what_is_missing(monkeypatch, capsys):
    """The serving image installs model/ and service/ only: ``saml bench`` exits 2 and names the
    missing package instead of failing to build the parser."""
    import sys

    monkeypatch.setitem(sys.modules, "bench.cli", None)  # import fails as if not installed
    assert main(["bench", "model", "--checkpoint", "x.pt"]) == 2
    assert "bench package is not installed" in capsys.readouterr().err
    assert build_parser().parse_args(["serve", "--model", "m.onnx"]).command == "serve"


def test_the_wheel_ships_the_code_packages_and_no_checkpoints():
    import tomllib
    from pathlib import Path

    from setuptools import find_namespace_packages

    root = Path(__file__).resolve().parents[2]
    find = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]
    tops = {p.split(".")[0] for p in find_namespace_packages(str(root), include=find["include"])}
    assert tops == {"model", "service", "bench", "load_tests"}
