"""Benchmarks: the figures of README's Performance section, each a command that prints them.

``cli``                ``saml bench model | train | service``: the parsers (no heavy imports)
``model``              ``saml bench model``: per-backend forward latency at batch 1, 8, 32
                       (``typical_scene``: the SPEC §6 scene every model benchmark uses)
``forward``            eager forward time of the typical scene, per module
``shapes``             one ONNX graph with fixed against dynamic axes
``int8``               dynamic int8 quantisation of the cached ONNX graph against float32
``onnx_profile``       ONNX Runtime's profiler over the cached graph at a planner's batch
``train``              ``saml bench train``: training samples/s and per-stage step time; ``--ab``
``service``            ``saml bench service``: ``saml serve`` on loopback under the load tests'
                       REST, 32-stream and planner clients (``service_args``: its flags)
``rest_call_cost``     the server's CPU per ``POST /predict``, offline
``stream_frame_cost``  the server's CPU per stream frame, offline
``soak``               minutes of REST and stream load while sampling the server's RSS
``profile_summary``    py-spy and cProfile samples charged to the service's stages

Benchmarks depend on the model, the service and ``load_tests`` (the load generators); nothing in
the service or the inference runtime imports them.
"""
