"""Replaying many bags: finding them, worker processes, and a summary across bags.

Each bag is replayed exactly as a single ``sihd_replay BAG --out DIR`` would,
into its own output folder; a bag that fails is reported in the summary and
the others go on. ``summary.json`` and ``summary.md`` gather, per bag and
joint, the input duration and rate, warnings, σ (Table 1) and RMSE figures.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from contextlib import redirect_stderr, redirect_stdout
import io
import json
from pathlib import Path
import sys
from typing import Any, Callable, Iterator, Sequence

from sihd_ros.bags.reader import BagError
from sihd_ros.output import atomic_output, OutputExistsError
from sihd_ros.replay.cli import default_output
from sihd_ros.replay.methods import cell, LABELS, METHODS, QUANTITIES

#: Errors of bad input or options: reported without a traceback.
EXPECTED_ERRORS = (BagError, ValueError, OutputExistsError, OSError)
BAG_SUFFIXES = ('.mcap', '.bag')


def is_bag(path: Path) -> bool:
    """Whether ``path`` names one bag (or nothing) rather than a folder of bags."""
    path = Path(path)
    return not path.is_dir() or (path / 'metadata.yaml').is_file()


def find_bags(paths: Sequence[Path]) -> list[Path]:
    """Bags named or inside the folders named: rosbag2 directories, ``.mcap``, ``.bag``.

    A folder's entries are taken in name order, subfolders searched in turn;
    hidden entries and sihd_replay output folders (with a ``report.json``) are
    skipped.
    """
    bags: list[Path] = []
    for path in map(Path, paths):
        bags += [path] if is_bag(path) else list(_bags_in(path))
    return bags


def _bags_in(folder: Path) -> Iterator[Path]:
    for entry in sorted(folder.iterdir()):
        if entry.name.startswith('.'):
            continue
        if entry.is_dir():
            if (entry / 'metadata.yaml').is_file():
                yield entry
            elif not (entry / 'report.json').is_file():
                yield from _bags_in(entry)
        elif entry.suffix in BAG_SUFFIXES:
            yield entry


def output_names(bags: Sequence[Path]) -> list[str]:
    """One distinct output folder name per bag: its name, numbered when repeated."""
    names: list[str] = []
    for bag in bags:
        stem = bag.stem if bag.suffix in BAG_SUFFIXES else bag.name
        name, k = stem, 2
        while name in names:
            name, k = f'{stem}-{k}', k + 1
        names.append(name)
    return names


def replay_one(run: Callable[[argparse.Namespace], Path], args: argparse.Namespace,
               bag: Path, out: Path) -> dict[str, Any]:
    """Replay one bag into ``out``; returns its summary entry (never raises)."""
    bag_args = argparse.Namespace(**{**vars(args), 'bag': bag, 'out': out})
    printed = io.StringIO()
    entry: dict[str, Any] = {'bag': str(bag), 'output': str(out)}
    try:
        with redirect_stdout(io.StringIO()), redirect_stderr(printed):
            run(bag_args)
        report = json.loads((out / 'report.json').read_text())
        entry.update(status='ok', **bag_summary(report))
    except EXPECTED_ERRORS as error:
        entry.update(status='failed', error=str(error))
    except Exception as error:  # noqa: B902 - a bug on one bag must not stop the others
        entry.update(status='failed', error=f'{type(error).__name__}: {error}')
    entry['messages'] = printed.getvalue().splitlines()
    return entry


def bag_summary(report: dict[str, Any]) -> dict[str, Any]:
    """Per-bag figures of the summary, taken from a ``report.json`` (its warnings too)."""
    info = report['input']
    joints = {}
    for name, entry in report['joints'].items():
        joints[name] = {
            'sigma': entry['sigma'],
            'sihd2_vs_diop_rmse': {key: value['rmse']
                                   for key, value in entry['sihd2_vs_diop'].items()},
        }
        if 'ground_truth_rmse' in entry:
            joints[name]['ground_truth_rmse'] = entry['ground_truth_rmse']
    return {'duration_s': info['duration_s'], 'rate_hz': info['rate_hz'],
            'samples': info['samples'], 'warnings': report['warnings'], 'joints': joints}


def markdown(entries: Sequence[dict[str, Any]]) -> str:
    """``summary.md``: bags, then one row per bag and joint."""
    failed = sum(e['status'] != 'ok' for e in entries)
    lines = ['# sihd_replay summary', '',
             f'{len(entries)} bags, {len(entries) - failed} replayed, {failed} failed.', '',
             '| bag | status | duration (s) | rate (Hz) | samples | warnings / error |',
             '|---|---|---|---|---|---|']
    for e in entries:
        if e['status'] == 'ok':
            notes = '; '.join(f'{w["code"]}: {w["message"]}' for w in e['warnings']) or 'none'
            lines.append(f'| {e["bag"]} | ok | {cell(e["duration_s"])} | '
                         f'{cell(e["rate_hz"])} | {e["samples"]} | {notes} |')
        else:
            lines.append(f'| {e["bag"]} | **failed** | | | | {e["error"]} |')
    # A column per method any report has (``--methods``); '–' for a bag without it.
    ran = {m for e in entries for joint in e.get('joints', {}).values()
           for m in joint['sigma'][QUANTITIES[0]]}
    columns = [(key, method) for key in QUANTITIES for method in METHODS if method in ran]
    lines += ['', '## Per joint', '',
              '| bag | joint | ' + ' | '.join(f'σ {LABELS[m]} {k[:3]}.' for k, m in columns)
              + ' | RMSE SIHD-2 vs Diop vel. | acc. | RMSE SIHD-2 vs truth vel. | acc. |',
              '|---|---|' + '---|' * (len(columns) + 4)]
    for e in entries:
        for name, joint in e.get('joints', {}).items():
            truth = joint.get('ground_truth_rmse', {})
            cells = [cell(joint['sigma'][k].get(m)) for k, m in columns]
            cells += [cell(joint['sihd2_vs_diop_rmse'][k]) for k in QUANTITIES]
            cells += [cell(truth[k]['sihd2']) if truth else 'no truth' for k in QUANTITIES]
            lines.append(f'| {e["bag"]} | {name} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines) + '\n'


def _write_text(path: Path, text: str) -> None:
    with atomic_output(path, force=True) as staging:
        staging.write_text(text)


def main(args: argparse.Namespace, run: Callable[[argparse.Namespace], Path]) -> int:
    """Replay every bag of ``args.bags`` into ``args.out``; 1 if any failed."""
    from sihd_ros.progress import progress_bar
    bags = find_bags(args.bags)
    if not bags:
        print(f'sihd_replay: error: no bags in {", ".join(map(str, args.bags))}',
              file=sys.stderr)
        return 1
    root = args.out
    if root is None:
        if len(args.bags) > 1:
            print('sihd_replay: error: give --out for several bags', file=sys.stderr)
            return 1
        root = default_output(Path(args.bags[0]))  # a folder of bags: <folder>_sihd/
    outs = [root / name for name in output_names(bags)]
    root.mkdir(parents=True, exist_ok=True)
    entries: list[dict[str, Any]] = []
    with progress_bar('bags', total=len(bags), unit='bag') as advance:
        if args.jobs == 1:
            for bag, out in zip(bags, outs):
                entries.append(replay_one(run, args, bag, out))
                advance(1)
        else:
            with ProcessPoolExecutor(min(args.jobs, len(bags))) as pool:
                futures = [pool.submit(replay_one, run, args, bag, out)
                           for bag, out in zip(bags, outs)]
                for bag, out, future in zip(bags, outs, futures):
                    try:
                        entries.append(future.result())
                    except Exception as error:  # noqa: B902 - a worker died (killed, no memory)
                        entries.append({'bag': str(bag), 'output': str(out), 'status': 'failed',
                                        'error': f'worker process: {error}', 'messages': []})
                    advance(1)
    failed = [e for e in entries if e['status'] != 'ok']
    _write_text(root / 'summary.json', json.dumps(
        {'bags': entries, 'replayed': len(entries) - len(failed), 'failed': len(failed)},
        indent=2) + '\n')
    _write_text(root / 'summary.md', markdown(entries))
    for entry in entries:
        for line in entry['messages']:
            print(f'{entry["bag"]}: {line}', file=sys.stderr)
        state = 'ok' if entry['status'] == 'ok' else f'FAILED: {entry["error"]}'
        print(f'{entry["bag"]} -> {entry["output"]}: {state}')
    print(f'\n{len(entries) - len(failed)} of {len(entries)} bags replayed; wrote '
          f'{root}/summary.md, summary.json')
    return 1 if failed else 0
