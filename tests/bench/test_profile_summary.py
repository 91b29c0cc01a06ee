"""py-spy's collapsed stacks charged to the service's stages."""

from __future__ import annotations

from bench.profile_summary import stack_stage, summarize_raw

PREDICT = ("_bootstrap (threading.py:995);run (concurrent/futures/thread.py:58);"
           "predict_sync (/work/main/service/dataplane.py:380);run (/work/main/service/dataplane.py:405);"
           "predict (/work/main/model/inference/predictor.py:329)")


def test_the_innermost_known_frame_decides():
    assert stack_stage(PREDICT + ";build_sample (/work/main/model/transforms.py:340);interp (numpy/lib/x.py:1)") \
        == "preprocess"
    assert stack_stage(PREDICT + ";run_cached (/work/main/model/inference/predictor.py:108);"
                                 "forward (/work/main/model/saml/encoder.py:255)") == "network"
    assert stack_stage(PREDICT + ";_to_world (/work/main/model/inference/predictor.py:370)") == "postprocess"
    assert stack_stage("run (asyncio/events.py:84);predict (/work/main/service/rest.py:150);"
                       "model_validate_json (pydantic/main.py:700)") == "parse_validate"
    assert stack_stage("run (asyncio/events.py:84);_run_once (asyncio/base_events.py:1900)") == "event_loop"
    assert stack_stage("handle (uvicorn/protocols/http/h11_impl.py:400)") == "http"
    assert stack_stage("main (x.py:1)") == "other"


def test_shares_of_busy_samples():
    raw = "\n".join([PREDICT + ";build_sample (/work/main/model/transforms.py:340) 30",
                     PREDICT + ";forward (/work/main/model/saml/saml.py:10) 60",
                     "select (selectors.py:468) 10", "garbage line without count", ""])
    out = summarize_raw(raw)
    assert out["samples"] == 100
    assert out["share_percent"] == {"network": 60.0, "preprocess": 30.0, "other": 10.0}
