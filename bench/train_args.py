"""The flags of ``saml bench train`` and the levers it can switch (no heavy imports, so building
the ``saml`` parser stays fast)."""

from __future__ import annotations

import argparse

# TrainConfig's training-speed levers: ``--without`` turns each one off for a whole run
LEVERS = ("precompute_tail_metrics", "trim_padding", "share_lanes", "skip_padded_rows",
          "factor_gru_input", "best_mode_decoding")
# levers that are attributes of the model's modules: ``--ab`` switches them between steps of one run
AB_LEVERS = {"factor_gru_input": "decoder", "best_mode_decoding": "decoder", "skip_padded_rows": "encoder"}


def add_arguments(bt: argparse.ArgumentParser) -> None:
    from model.config import PROFILES

    bt.add_argument("--data", action="append", required=True, help="SOURCE:PATH (repeatable)")
    bt.add_argument("--profile", choices=sorted(PROFILES), required=True)
    bt.add_argument("--batch-size", type=int, help="default: the profile's (256 highway, 32 urban)")
    bt.add_argument("--steps", type=int, default=10, help="timed steps (default 10)")
    bt.add_argument("--warmup", type=int, default=2, help="untimed steps first (default 2)")
    bt.add_argument("--threads", type=int, help="torch intra-op threads (default: torch's)")
    bt.add_argument("--without", action="append", default=[], choices=LEVERS,
                    help="turn a training-speed lever off (repeatable), to measure what it gives")
    bt.add_argument("--ab", choices=sorted(AB_LEVERS),
                    help="instead: this lever on and off at alternate steps of one run, on the same batches")
    bt.add_argument("--pairs", type=int, default=30, help="--ab: timed on/off step pairs (default 30)")
    bt.add_argument("--workers", type=int, default=0,
                    help="DataLoader worker processes (default 0: batches built on the training thread)")
    bt.add_argument("--group-by-size", action="store_true",
                    help="batches of scenes with similar neighbour counts (off in saml train)")
    bt.add_argument("--model-config", help="JSON of SAMLConfig overrides")
    bt.add_argument("--json", help="write the figures here")
