"""A training run's epochs as the table docs/experiments.md shows, from the run's log (what
`gesture-study train` printed), so that a record of a run is copied by a script, not by hand.

    gesture-study train ... 2>&1 | tee run.log
    python docs/epoch_table.py run.log              # every epoch
    python docs/epoch_table.py run.log 17 32        # epochs 17 to 32
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

# one epoch's line of the log (the progress bar's carriage returns set aside)
EPOCH = re.compile(r"^epoch\s+(?P<epoch>\d+)\s+loss .*?\((?P<terms>[^)]*)\).*?val_mse (?P<val_mse>[\d.]+)"
                   r"\s+clips: fgd (?P<fgd>[\d.]+) accel/GT (?P<accel>[\d.]+) semantic (?P<semantic>[\d.]+)")
ROWS = [("val MSE", "val_mse", 3), ("clips: FGD", "fgd", 2), ("clips: accel/GT", "accel", 2),
        ("clips: semantic", "semantic", 3), ("adversarial term", "adv", 2), ("critic loss", "critic", 2)]


def epochs(log: str) -> dict[int, dict[str, float]]:
    """Each epoch's figures in a training log: {epoch: {name: value}} (the adversarial and critic
    terms only where the run had a critic)."""
    found = {}
    for line in log.replace("\r", "\n").splitlines():
        match = EPOCH.match(line)
        if match:
            terms = {name: float(value) for name, value in re.findall(r"(\w+) ([\d.]+)", match["terms"])}
            found[int(match["epoch"])] = {**terms, **{k: float(match[k]) for k in ("val_mse", "fgd", "accel", "semantic")}}
    return found


def markdown(figures: dict[int, dict[str, float]], first: int | None = None, last: int | None = None) -> str:
    shown = [e for e in sorted(figures) if (first is None or e >= first) and (last is None or e <= last)]
    if not shown:
        raise SystemExit("epoch_table: no epoch lines in that range of the log")
    lines = ["| epoch | " + " | ".join(map(str, shown)) + " |", "| --- |" + " --- |" * len(shown)]
    for label, key, digits in ROWS:
        if all(key in figures[e] for e in shown):
            lines.append(f"| {label} | " + " | ".join(f"{figures[e][key]:.{digits}f}" for e in shown) + " |")
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("log", type=Path)
    parser.add_argument("first", type=int, nargs="?")
    parser.add_argument("last", type=int, nargs="?")
    args = parser.parse_args()
    print(markdown(epochs(args.log.read_text(encoding="utf-8", errors="replace")), args.first, args.last))


if __name__ == "__main__":
    main()
