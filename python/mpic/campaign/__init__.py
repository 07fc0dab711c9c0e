"""`mpic campaign`: many randomized episodes of a scenario, one row each, the safety invariants measured on the
arm, and a report; in this process or on Ray (a local instance or a cluster), resumable.

    spec = load_spec("safety")                       # a built-in spec, a YAML path, or a scenario name
    summary = run_campaign(spec, Path("camp"), episodes=1000)
"""

from mpic.campaign.draws import draw_episode, overrides_of
from mpic.campaign.engine import identical_tables, load_folder_spec, read_rows, run_campaign, summarise
from mpic.campaign.episode import run_episode, simulate_episode
from mpic.campaign.invariants import INVARIANTS
from mpic.campaign.report import replay, worst_episodes
from mpic.campaign.spec import CampaignSpec, builtin_specs, load_spec, parse_spec

__all__ = ["INVARIANTS", "CampaignSpec", "builtin_specs", "draw_episode", "identical_tables", "load_folder_spec",
           "load_spec", "overrides_of", "parse_spec", "read_rows", "replay", "run_campaign", "run_episode",
           "simulate_episode", "summarise", "worst_episodes"]
