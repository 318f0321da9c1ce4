"""`recna reproduce` under several root seeds: which of the claims hold under each.

One committed run (root seed 2009) is one draw of teachers, demonstrations, networks and tests.
This runs the whole pipeline (``app.experiments.reproduce.run_reproduce``, the full plan unless
``--quick``) once per root seed, each into ``--out``/seed_S, and prints a table: each claim, and
for each seed whether its requirement held (``yes`` / ``no``), then the number held per seed and
per claim. ``--json FILE`` also writes every seed's claims. About a minute a seed on two cores.

    .venv/bin/python docs/studies/reproduce_seeds.py --seeds 1,2,3,4,5 --out /tmp/reproduce-seeds
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


def claims_table(by_seed: dict[int, list[dict]]) -> str:
    """A markdown table: a row per claim (in the first seed's order), a column per seed."""
    seeds = list(by_seed)
    names = [c["claim"] for c in by_seed[seeds[0]]]
    held = {s: {c["claim"]: c["required_held"] for c in claims} for s, claims in by_seed.items()}
    lines = ["| claim | " + " | ".join(f"seed {s}" for s in seeds) + " | held |",
             "|---|" + "---|" * len(seeds) + "---|"]
    for name in names:
        marks = [held[s].get(name) for s in seeds]
        cells = ["-" if m is None else ("yes" if m else "**no**") for m in marks]
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {sum(bool(m) for m in marks)}/{len(seeds)} |")
    totals = [f"{sum(held[s].values())}/{len(held[s])}" for s in seeds]
    lines.append("| all claims | " + " | ".join(totals) + " | |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="1,2,3,4,5", help="root seeds, comma-separated (default 1,2,3,4,5)")
    parser.add_argument("--quick", action="store_true", help="the quick plan (for a smoke run)")
    parser.add_argument("--out", type=Path, default=Path(tempfile.gettempdir()) / "reproduce-seeds")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    parser.add_argument("--json", type=Path, default=None, help="also write {seed: claims} to this file")
    a = parser.parse_args(argv)
    from app.experiments.executors import local_pool
    from app.experiments.plan import FULL, QUICK
    from app.experiments.reproduce import run_reproduce
    from worlds.fileio import atomic_write_bytes

    by_seed: dict[int, list[dict]] = {}
    with local_pool(a.workers) as pool:
        for seed in (int(s) for s in a.seeds.split(",")):
            results = run_reproduce(a.out / f"seed_{seed}", replace(QUICK if a.quick else FULL, seed=seed), pool)
            by_seed[seed] = results["claims"]
            held = sum(c["required_held"] for c in results["claims"])
            print(f"seed {seed}: {held}/{len(results['claims'])} claims held, {results['seconds']} s", flush=True)
    print(claims_table(by_seed))
    if a.json:
        atomic_write_bytes(a.json, (json.dumps({str(s): c for s, c in by_seed.items()}, indent=2) + "\n").encode())


if __name__ == "__main__":
    main()
