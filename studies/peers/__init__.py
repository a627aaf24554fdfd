"""Peers: the paper bed computed by someone else's code (LIGGGHTS 3.8), measured with ours.

``liggghts`` runs the deck, ``dump`` reads its frames as Samples, ``comparison`` runs softdem on
the same scene and compares the two profiles; ``ensemble`` runs drives x packings x contact
rules of both codes and pools them with the error bars of ``statistics``.
"""
from .comparison import (DENSE_ETA, SOFTDEM_LIGGGHTS_OPTIONS, CentreOfMass, compare_liggghts,
                         compare_tables, main, plot_comparison, profile_from_samples,
                         run_softdem_profile, softdem_equivalent, summarise)
from .dump import read_dump
from .ensemble import Case, analyse_drive, load_case, rules_table, run_case
from .liggghts import (DECK_SEED, PACKING_SEEDS, PEER_DECK, LiggghtsMissing, LiggghtsRun,
                       LiggghtsSettled, LiggghtsWindow, copy_deck, liggghts_executable,
                       liggghts_settled_state, recording_steps, run_liggghts, run_logged,
                       settle_command, settle_liggghts, vibrate_command)
from .statistics import Pooled, autocorrelation_time, block_jackknife, pool

__all__ = ["PEER_DECK", "DECK_SEED", "PACKING_SEEDS", "LiggghtsMissing", "LiggghtsRun",
           "LiggghtsSettled", "LiggghtsWindow", "settle_liggghts", "Case", "run_case",
           "load_case", "analyse_drive", "rules_table", "Pooled", "pool",
           "autocorrelation_time", "block_jackknife",
           "liggghts_executable", "copy_deck", "settle_command", "vibrate_command", "run_logged",
           "recording_steps", "run_liggghts", "liggghts_settled_state", "read_dump",
           "CentreOfMass", "softdem_equivalent", "SOFTDEM_LIGGGHTS_OPTIONS", "DENSE_ETA",
           "profile_from_samples", "run_softdem_profile", "compare_tables", "summarise",
           "compare_liggghts", "plot_comparison", "main"]
