"""Load generators and hostile probes for the prediction service (loopback only, bounded
runs; the benchmarks that drive them are in ``bench``).

``scenes``              simulation windows -> v1 requests (small / typical / dense) and 10 Hz streams
``rest_client``         open-loop REST ``POST /predict`` client (fixed rate, asyncio + httpx)
``grpc_stream_client``  open-loop gRPC ``StreamPredict`` client (N streams, fixed 10 Hz schedule)
``report``              latency statistics, JSON and Markdown
``server_metrics``      the server's own Prometheus histograms (scrape, diff, quantiles)
``locustfile``          the same REST load for locust
``probe_hostile``       a hostile client's probe of ``saml serve`` (issue 11), before/after figures
"""
