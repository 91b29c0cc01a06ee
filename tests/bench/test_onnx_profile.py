import json

from bench.onnx_profile import kernel_shares


def test_kernel_shares_sum_kernel_time_per_operator_and_node(tmp_path) -> None:
    events = [
        {"cat": "Node", "name": "/enc/gru/GRU_kernel_time", "dur": 30, "args": {"op_name": "GRU"}},
        {"cat": "Node", "name": "/dec/gru/GRU_kernel_time", "dur": 10, "args": {"op_name": "GRU"}},
        {"cat": "Node", "name": "/dec/gru/GRU_kernel_time", "dur": 5, "args": {"op_name": "GRU"}},
        {"cat": "Node", "name": "/head/MatMul_kernel_time", "dur": 7, "args": {"op_name": "MatMul"}},
        {"cat": "Node", "name": "/head/MatMul_fence_before", "dur": 99, "args": {"op_name": "MatMul"}},
        {"cat": "Session", "name": "model_run", "dur": 1000, "args": {}},
    ]
    path = tmp_path / "profile.json"
    path.write_text(json.dumps(events))
    by_op, by_node = kernel_shares(str(path))
    assert by_op == {"GRU": 45, "MatMul": 7}
    assert by_node == {"/enc/gru/GRU": 30, "/dec/gru/GRU": 15, "/head/MatMul": 7}
