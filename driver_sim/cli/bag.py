# SPDX-License-Identifier: Apache-2.0
"""Inspect bags and salvage what a killed recorder left."""

from __future__ import annotations

import argparse

from driver_sim.cli.common import emit
from driver_sim.io.bag import read_bag_metadata, topic_spans
from driver_sim.io.bag_salvage import salvage_bag

__all__ = ['add_arguments', 'run']


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``driver-sim bag``."""
    sub = p.add_subparsers(dest='action', metavar='ACTION', required=True)
    s = sub.add_parser('salvage', help='rebuild a readable bag from a killed recording')
    s.add_argument('bag', help='bag directory')
    s.add_argument('--out', default=None, help='new bag (default: <bag>_salvaged)')
    s.add_argument('--json', action='store_true', help='one JSON line')
    i = sub.add_parser('info', help='per topic: messages, rate, offered QoS; the duration and '
                       'trial metadata of a bag')
    i.add_argument('bag', help='bag directory')
    i.add_argument('--json', action='store_true', help='one JSON line')


def run(args: argparse.Namespace) -> int:
    """Run the bag action."""
    if args.action == 'salvage':
        r = salvage_bag(args.bag, args.out)
        data = {'source': str(r.source), 'output': str(r.output), 'messages': r.messages,
                'per_topic': r.per_topic, 'truncated': r.truncated,
                'last_time_s': r.last_time_ns * 1e-9,
                'skipped': [{'offset': k.offset, 'length': k.length, 'reason': k.reason}
                            for k in r.skipped]}
        text = (f'recovered {r.messages} messages into {r.output}'
                + (' (the source ended in a partial record)' if r.truncated else '')
                + ''.join(f'\n  {t}: {n}' for t, n in sorted(r.per_topic.items()))
                + ''.join(f'\n  skipped {k.length} bytes at {k.offset}: {k.reason}'
                          for k in r.skipped))
        emit(data, as_json=args.json, text=text)
        return 0
    m = read_bag_metadata(args.bag)
    trial = m.trial
    spans = topic_spans(args.bag)
    per_topic = {m.stored.get(t, t): {'type': ty, 'messages': m.counts.get(t, 0),
                     'rate_hz': spans[t].rate_hz if t in spans else 0.0,
                     'qos': [f"{q.get('reliability')}/{q.get('durability')}/{q.get('depth')}"
                             for q in m.qos.get(t) or []]}
                 for t, ty in m.topics.items()}
    data = {'path': str(m.path), 'storage': m.storage, 'messages': m.message_count,
            'start_s': m.start_s, 'duration_s': m.duration_s, 'topics': per_topic,
            'trial': trial.to_dict() if trial else {}}
    width = max((len(t) for t in per_topic), default=0)
    text = (f'{m.path}: {m.message_count} messages over {m.duration_s:.3f} s from '
            f't = {m.start_s:.3f} s ({m.storage})\n'
            + '\n'.join(f"  {t:<{width}} {d['messages']:8d} msgs {d['rate_hz']:8.1f} Hz  "
                        f"{', '.join(d['qos']) or 'QoS not recorded'}  [{d['type']}]"
                        for t, d in sorted(per_topic.items()))
            + (f'\n  trial: session {trial.session}, index {trial.trial_index}, speed '
               f'{trial.speed_mps} m/s' if trial else ''))
    emit(data, as_json=args.json, text=text)
    return 0
