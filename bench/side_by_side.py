"""
Runs side by side: code trees of two revisions, and training runs at equal wall time.

``source_tree`` exports the packages of a git revision, so a benchmark can run the code of
before and after a change in two processes at once (``bench_env_throughput.py``,
``bench_dataset_generate.py``, ``bench_sim_outputs.py``). ``run_together`` and ``compare``
start training runs together, wait, and compare their curves (``bench_imitator_algos.py``:
PPO against SuperTrack, ``bench_student_finetune.py``: cached encoder features against
end-to-end fine-tuning). Runs started together share whatever else loads the machine alike;
each run's own ``max_wall_minutes`` ends it, so both get the same wall time.
"""

import json
import os
from pathlib import Path
import subprocess
import sys

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

REPO = Path(__file__).resolve().parents[1]

COLORS = ('tab:blue', 'tab:red', 'tab:green', 'tab:orange')


def source_tree(rev: str, into: Path) -> list[Path]:
    """
    Return the package folders (``src/<package>``) of git revision ``rev``.

    ``worktree`` is the working tree itself; any other revision is exported (``git archive``)
    under ``into``. Put the folders first on PYTHONPATH to run that revision's code.
    """
    if rev == 'worktree':
        root = REPO
    else:
        root = into / f'rev_{rev}'
        root.mkdir(parents=True)
        archive = subprocess.run(['git', '-C', str(REPO), 'archive', rev, 'src'],
                                 capture_output=True, check=True).stdout
        subprocess.run(['tar', '-x', '-C', str(root)], input=archive, check=True)
    return sorted(p for p in (root / 'src').iterdir() if (p / p.name).is_dir())


class TreeProcess:
    """
    A benchmark child running one code tree, driven round by round over its stdin.

    ``script`` is started with ``args`` (JSON) and the ``tree``'s packages first on
    PYTHONPATH; it prints one JSON line when ready, then answers each ``{"ticks": N}`` line
    with one JSON line of measurements, and exits on ``{"ticks": 0}``.
    """

    def __init__(self, script: Path, tree: list[Path], args: dict) -> None:
        env = dict(os.environ)
        paths = [str(p) for p in tree] + [env.get('PYTHONPATH', '')]
        env['PYTHONPATH'] = os.pathsep.join(paths)
        self.proc = subprocess.Popen([sys.executable, str(script), json.dumps(args)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     text=True, env=env, cwd=str(REPO))
        self._read()

    def _read(self) -> dict:
        line = self.proc.stdout.readline()
        if not line:
            raise SystemExit(f'a benchmark child exited with {self.proc.wait()}')
        return json.loads(line)

    def run(self, ticks: int) -> dict:
        """Ask for one round of ``ticks``; return its measurements."""
        self.proc.stdin.write(json.dumps({'ticks': ticks}) + '\n')
        self.proc.stdin.flush()
        return self._read()

    def close(self) -> None:
        """End the child."""
        self.proc.stdin.write(json.dumps({'ticks': 0}) + '\n')
        self.proc.stdin.flush()
        self.proc.wait(timeout=60)


def run_together(commands: dict[str, list[str]], out: Path) -> dict[str, int]:
    """Start every command at once (console to OUT/NAME.log), wait for all; exit codes."""
    procs = {}
    for name, cmd in commands.items():
        log = (out / f'{name}.log').open('w')
        procs[name] = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
    return {name: p.wait() for name, p in procs.items()}


def read_jsonl(path: Path) -> list[dict]:
    """Return the rows of a JSONL log (none if it is missing)."""
    if not path.is_file():
        return []
    return [json.loads(x) for x in path.read_text().splitlines() if x.strip()]


def _percent(fraction: float | None) -> str:
    """Return a fraction as a percentage, '-' where it was not measured."""
    return '-' if fraction is None else f'{100 * fraction:.1f}'


def compare(runs: dict[str, Path], count_key: str, plot: Path) -> None:
    """
    Print each run's evaluations and plot them.

    Success and E_g-mpjpe against wall time, the held-out time up against ``count_key``
    (ticks or samples). ``runs`` maps a label to a run folder (its ``evals.jsonl``) or
    to an evaluations file itself (a run of an earlier session: comparable at equal
    counts, not equal wall time).
    """
    fig, (ax_s, ax_e, ax_u) = plt.subplots(1, 3, figsize=(16, 4.5))
    print(f'{"run":>12} {"wall min":>8} {count_key:>10} {"train succ":>10} {"val succ":>8} '
          f'{"val g-mpjpe":>11} {"val up %":>8}')
    for (name, source), color in zip(runs.items(), COLORS):
        evals = read_jsonl(source if source.suffix == '.jsonl' else source / 'evals.jsonl')
        for e in evals:
            v = e.get('val', {})
            print(f'{name:>12} {e["wall_s"] / 60:8.1f} {e.get(count_key, 0):10,} '
                  f'{e["success_rate"]:10.3f} {v.get("success_rate", float("nan")):8.3f} '
                  f'{v.get("g_mpjpe_mm", float("nan")):11.1f} '
                  f'{_percent(v.get("time_up_fraction")):>8}')
        if not evals:
            continue
        minutes = [e['wall_s'] / 60 for e in evals]
        ax_s.plot(minutes, [e['success_rate'] for e in evals], 'o--', color=color,
                  label=f'{name}, train')
        val = [(m, e.get(count_key, 0), e['val'])
               for m, e in zip(minutes, evals) if 'val' in e]
        if val:
            ax_s.plot([m for m, _, _ in val], [v['success_rate'] for _, _, v in val], 'o-',
                      color=color, label=f'{name}, val')
            ax_e.plot([m for m, _, _ in val], [v['g_mpjpe_mm'] for _, _, v in val], 's-',
                      color=color, label=f'{name}, val')
            up = [(c, v['time_up_fraction']) for _, c, v in val if 'time_up_fraction' in v]
            ax_u.plot([c for c, _ in up], [100 * f for _, f in up], 'd-', color=color,
                      label=f'{name}, val')
    ax_s.set(xlabel='wall time (min)', ylabel='success (0.5 m)', title='success, equal wall time')
    ax_e.set(xlabel='wall time (min)', ylabel='E_g-mpjpe (mm)', title='val E_g-mpjpe')
    ax_u.set(xlabel=count_key, ylabel='time up (%)', title=f'val time up, equal {count_key}')
    for ax in (ax_s, ax_e, ax_u):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(plot, dpi=110)
    plt.close(fig)
    print(f'plot: {plot}')
