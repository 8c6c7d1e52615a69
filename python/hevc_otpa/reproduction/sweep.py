"""The documented DWA sweep behind Hybrid A*-DWA's parameters.

Each configuration changes :class:`hevc_otpa.sim.DWAConfig` fields — Fox,
Burgard & Thrun's weights α (``heading``), β (``clearance``), γ
(``velocity``), the progress term δ, the rollout ``horizon``, the window's
turn-rate resolution ``n_w`` and the backing-up speed ``reverse_speed`` —
one or two at a time around the defaults. Every configuration runs the same
Table 3 episodes (four moving discs) on seeds of the ``sweep`` stream, which
the evaluation never uses, so the tuned defaults are not fitted to the
episodes they are judged on. ``hevc-otpa reproduce --sweep-dwa`` runs it
and the report shows it.
"""

from __future__ import annotations

from .workloads import DENSITIES, Chunk

__all__ = ["SWEEP", "sweep_chunks"]

#: DWA configurations of the sweep (changes from the DWAConfig defaults)
SWEEP: tuple[dict, ...] = (
    {},
    {"progress": 0.0},  # the original objective: heading, clearance, velocity only
    {"heading": 0.8},
    {"clearance": 0.5},
    {"velocity": 0.6},
    {"horizon": 2.5},
    {"reverse_speed": 0.6},
)


def sweep_chunks(episodes: int, seed: int = 0) -> list[Chunk]:
    """One chunk per (configuration, density) of ``episodes`` episodes."""
    out = []
    for cfg in SWEEP:
        opts = tuple(sorted(cfg.items()))
        for d in DENSITIES:
            out.append(Chunk(f"sweep/{d}", "hybrid-astar", 0, episodes, seed, opts))
    return out
