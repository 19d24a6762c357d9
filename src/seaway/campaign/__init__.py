"""Campaigns: scenario sets x planners x diagnosers x seeds, run and scored at scale.

``seaway campaign SPEC --out DIR`` (docs/campaigns.md) expands a spec
(``spec.expand``), runs it on a local process pool or a Dask cluster
(``runner.run_campaign``), scores each run (``scoring``, docs/scoring.md) and writes
``DIR/runs.parquet`` and ``DIR/ships.parquet`` (``store``); ``seaway report DIR``
turns them into a Markdown and HTML report (``report``).
"""

from seaway.campaign.runner import CampaignOutcome, run_campaign
from seaway.campaign.spec import CampaignSpec, SpecError, expand, load_spec, parse_spec

__all__ = ["CampaignOutcome", "CampaignSpec", "SpecError", "expand", "load_spec",
           "parse_spec", "run_campaign"]
