"""What the committed paper-000 campaign ran with, for the scripts beside it: its M0
(``learners/m0.npz``) and its ``--episodes`` and ``--seed`` (``campaign.json``), so that a
script pours the campaign's own contexts."""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).parent
M0 = HERE / "learners" / "m0.npz"
POURS, SEED = 15, 1  # the committed campaign's --episodes and --seed
