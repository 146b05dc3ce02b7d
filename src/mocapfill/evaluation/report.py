"""An evaluation written out: markdown tables, a CSV of every trial, PNG figures."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from .experiment import Evaluation
from .published import GENERALIZATION, TABLE2, TEST_TAKES, format_figure

METRIC_NOTE = (
    "RMSE over the removed samples only, in cm: per coordinate (the paper's measure) in the tables, "
    "3D Euclidean distance in the CSV (`rmse3d_cm`). Every removed sample that a method filled counts, "
    "exact reconstructions included (the paper's code kept only errors above 1e-9, `error[error > 1e-9]`, "
    "which drops them); where a method leaves removed samples unfilled the share it filled is given."
)
DIFFERS = (
    "What differs from the paper: our networks were trained on the data their model cards list "
    "(../shared/data: minutes of real 41-marker takes, not the paper's hours of CMU data); of the "
    "paper's test takes only 85_02 (jump turn) is available, 102_03 (basketball) and 14_01 (boxing) are not; "
    "the paper's random gaps hit 10/20/30 % of the markers in each frame, ours 10/20/30 % of all marker "
    "samples in gaps of N(10, 5) frames."
)


def _take_id(name: str) -> str:
    return Path(name).stem


def _cell(stats) -> str:
    mean, sd, _, filled, n = stats
    if not np.isfinite(mean):
        return "not filled"
    text = f"{mean:.2f} ± {sd:.2f}" if n > 1 else f"{mean:.2f}"
    return text + (f" ({100 * filled:.0f} % filled)" if filled < 0.995 else "")


def _conditions(ev: Evaluation, take: str) -> list[str]:
    seen: dict[str, float] = {}
    for r in ev.rows:
        if r.take == take:
            seen.setdefault(r.condition, r.x)
    return sorted(seen, key=lambda c: seen[c])


def _methods(ev: Evaluation) -> list[str]:
    return list(dict.fromkeys(r.method for r in ev.rows))


def markdown(ev: Evaluation, figures: dict[str, str]) -> str:
    """The evaluation as a markdown report: a table per take, the paper's figures beside it, and the ``figures`` (take: image file) embedded.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.methods import get_method
    >>> from mocapfill.evaluation.experiment import Contender, run_protocol
    >>> ev = run_protocol("table2", [("85_02.c3d", take)], [Contender("linear", lambda: get_method("linear"))],
    ...                   seeds=(0,), progress=False)
    >>> text = markdown(ev, {})
    >>> text.splitlines()[0], "| 10 % missing | " in text, "Published (Table 2" in text
    ('# Evaluation: table2', True, True)
    """
    summary = ev.summary()
    methods = _methods(ev)
    lines = [f"# Evaluation: {ev.protocol}", "",
             f"Takes: {', '.join(_take_id(t) for t in ev.meta['takes'])}. Seeds: {', '.join(map(str, ev.meta['seeds']))}. "
             "Versions: " + ", ".join(f"{k} {v}" for k, v in ev.meta["versions"].items()) + ".", ""]
    for name, detail in ev.meta["methods"].items():
        if detail:
            lines.append(f"- `{name}`: {detail}")
    if any(ev.meta["methods"].values()):
        lines.append("")
    if ev.meta.get("note"):
        lines += [ev.meta["note"], ""]
    lines += [METRIC_NOTE, ""]
    for take in ev.meta["takes"]:
        conds = _conditions(ev, take)
        lines += [f"## {_take_id(take)}", "", "| condition | " + " | ".join(methods) + " |",
                  "|---|" + "---|" * len(methods)]
        for cond in conds:
            cells = [_cell(summary[(take, m, cond)]) if (take, m, cond) in summary else "" for m in methods]
            lines.append(f"| {cond} | " + " | ".join(cells) + " |")
        lines.append("")
        lines += _published(ev.protocol, _take_id(take))
        if take in figures:
            lines += [f"![{ev.protocol} on {_take_id(take)}]({figures[take]})", ""]
    return "\n".join(lines)


def _published(protocol: str, take_id: str) -> list[str]:
    motion = {v: k for k, v in TEST_TAKES.items()}.get(take_id)
    if protocol == "table2":
        if motion is None:
            return ["(The paper has no figures for this take.)", ""]
        rows = ["Published (Table 2, same take; the paper's training data and gap draw):", "",
                "| condition | " + " | ".join(TABLE2[10]) + " |", "|---|" + "---|" * len(TABLE2[10])]
        for rate, methods in TABLE2.items():
            rows.append(f"| {rate} % missing | " + " | ".join(format_figure(v.get(motion)) for v in methods.values())
                        + " |")
        return rows + ["", DIFFERS, ""]
    if protocol == "generalization":
        rows = ["Published (Tables 3 and 4; the paper tested basketball and boxing, not this take):", "",
                "| training set | LSTM basketball | LSTM boxing | Window basketball | Window boxing |",
                "|---|---|---|---|---|"]
        for variant in GENERALIZATION["lstm"]:
            lstm, win = GENERALIZATION["lstm"][variant], GENERALIZATION["window"][variant]
            rows.append(f"| {variant} | {format_figure(lstm['basketball'])} | {format_figure(lstm['boxing'])} | "
                        f"{format_figure(win['basketball'])} | {format_figure(win['boxing'])} |")
        return rows + ["", DIFFERS, ""]
    if protocol in ("gap-duration", "long-gaps") and motion is not None:
        return [f"The paper shows this experiment as a figure ({'4' if protocol == 'gap-duration' else '5'}) "
                "for basketball and boxing only; no figures to set beside these.", ""]
    return []


def write_csv(ev: Evaluation, path: Path) -> None:
    """Every trial's row as CSV at ``path``.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.methods import get_method
    >>> from mocapfill.evaluation.experiment import Contender, run_protocol
    >>> ev = run_protocol("table2", [("85_02.c3d", take)], [Contender("linear", lambda: get_method("linear"))],
    ...                   seeds=(0,), progress=False)
    >>> import csv, tempfile
    >>> from pathlib import Path
    >>> path = Path(tempfile.mkdtemp()) / "table2.csv"
    >>> write_csv(ev, path)
    >>> rows = list(csv.DictReader(open(path)))
    >>> len(rows), rows[0]["take"], rows[0]["method"], sorted(rows[0])[:3]
    (3, '85_02', 'linear', ['condition', 'filled', 'method'])
    """
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["protocol", "take", "method", "condition", "x", "seed", "rmse_cm", "rmse3d_cm", "filled",
                    "seconds"])
        for r in ev.rows:
            w.writerow([ev.protocol, _take_id(r.take), r.method, r.condition, r.x, r.seed, f"{r.rmse_cm:.4f}",
                        f"{r.rmse3d_cm:.4f}", f"{r.filled:.4f}", f"{r.seconds:.3f}"])


def plot(ev: Evaluation, take: str, path: Path) -> None:
    r"""A PNG figure of the evaluation on one take at ``path``: error against the protocol's axis, or over time (long-gaps).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.methods import get_method
    >>> from mocapfill.evaluation.experiment import Contender, run_protocol
    >>> ev = run_protocol("table2", [("85_02.c3d", take)], [Contender("linear", lambda: get_method("linear"))],
    ...                   seeds=(0,), progress=False)
    >>> import tempfile
    >>> from pathlib import Path
    >>> path = Path(tempfile.mkdtemp()) / "table2.png"
    >>> plot(ev, "85_02.c3d", path)
    >>> path.read_bytes()[:4]
    b'\x89PNG'
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summary = ev.summary()
    methods = _methods(ev)
    conds = _conditions(ev, take)
    if ev.protocol == "long-gaps":
        fig, axes = plt.subplots(1, len(conds), figsize=(5.5 * len(conds), 3.8), squeeze=False)
        for ax, cond in zip(axes[0], conds):
            for m in methods:
                if (take, m, cond) in ev.curves:
                    t, e = ev.curves[(take, m, cond)]
                    ax.plot(t, e, label=m, lw=1.3)
            ax.set_title(f"{_take_id(take)}: {cond} missing")
            ax.set_xlabel("time in the take (s)")
            ax.set_ylabel("RMSE (cm)")
            ax.set_yscale("log")
            ax.grid(alpha=0.3)
        axes[0][-1].legend(fontsize=8)
    else:
        fig, ax = plt.subplots(figsize=(7, 4))
        xs = {c: next(r.x for r in ev.rows if r.take == take and r.condition == c) for c in conds}
        for m in methods:
            pts = [(xs[c], summary[(take, m, c)]) for c in conds if (take, m, c) in summary]
            x = np.array([p[0] for p in pts])
            y = np.array([p[1][0] for p in pts])
            sd = np.array([p[1][1] for p in pts])
            ax.errorbar(x, y, yerr=sd, label=m, marker="o", ms=3, capsize=2, lw=1.2)
        ax.set_xlabel({"table2": "missing (% of marker samples)", "gap-duration": "gap length (frames)",
                       "generalization": "missing (%)"}.get(ev.protocol, "x"))
        ax.set_ylabel("RMSE per coordinate (cm)")
        ax.set_yscale("log")
        ax.set_title(f"{ev.protocol} on {_take_id(take)}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(ev: Evaluation, out_dir: Path) -> list[Path]:
    """Write the markdown report, the CSV, the run's facts (JSON) and a figure per take into ``out_dir``; the paths written.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.methods import get_method
    >>> from mocapfill.evaluation.experiment import Contender, run_protocol
    >>> ev = run_protocol("table2", [("85_02.c3d", take)], [Contender("linear", lambda: get_method("linear"))],
    ...                   seeds=(0,), progress=False)
    >>> import tempfile
    >>> from pathlib import Path
    >>> written = write_report(ev, Path(tempfile.mkdtemp()) / "report")
    >>> [p.name for p in written]
    ['table2.md', 'table2.csv', 'table2.json', 'table2-85_02.png']
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = {}
    written = []
    for take in ev.meta["takes"]:
        name = f"{ev.protocol}-{_take_id(take)}.png"
        plot(ev, take, out_dir / name)
        figures[take] = name
        written.append(out_dir / name)
    (out_dir / f"{ev.protocol}.md").write_text(markdown(ev, figures) + "\n")
    write_csv(ev, out_dir / f"{ev.protocol}.csv")
    (out_dir / f"{ev.protocol}.json").write_text(json.dumps(ev.meta, indent=2, default=str) + "\n")
    return [out_dir / f"{ev.protocol}.md", out_dir / f"{ev.protocol}.csv", out_dir / f"{ev.protocol}.json", *written]
