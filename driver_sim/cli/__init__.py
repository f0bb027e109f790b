# SPDX-License-Identifier: Apache-2.0
"""The ``driver-sim`` command: one sub-command per module in this package.

Each module offers ``add_arguments(parser)`` and ``run(args) -> int``. Errors print one
line to stderr and exit with 2 (``--debug`` shows the traceback). Degrees appear only here
(flags ending in ``-deg``); everything below is SI. Offline commands never import rclpy.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from typing import Any

from driver_sim.errors import DriverSimError, DriverSimWarning

__all__ = ['COMMANDS', 'build_parser', 'main']

#: command -> (module, one-line help)
COMMANDS = {
    'gains': ('gains', 'print the LQR preview controller of a driver model'),
    'simulate': ('simulate', 'simulate a virtual driver on a road (offline, no ROS)'),
    'road': ('road', 'generate a road and write it to a road file'),
    'experiment': ('experiment', 'run an experiment session with the ROS 2 node graph'),
    'bag': ('bag', 'inspect a bag, or salvage one a killed recorder left'),
    'identify': ('identify', 'identify driver models from recorded trials (offline)'),
    'results': ('results', 'export or show a results store'),
    'compare': ('compare', 'predict a stored fit on another trial: Xi, VAF, residual tests, '
                'figure'),
    'validate': ('validate', 'reproduce the chapter-4 validation against Table 4.2'),
    'report': ('report', 'figures and an HTML index of a results store'),
    'speed-choice': ('speed_choice', 'fit the chapter-2 speed-choice models to curve trials'),
    'demo': ('demo', 'the main job: run the demo session and summarise it'),
    'replay': ('replay', "render a recorded trial from the driver's eye to MP4 or PNGs"),
    'rerun': ('rerun', 're-drive identified drivers over their recorded trials and compare '
              '(derived-model validation)'),
    'watch': ('watch', 'watch a running session: trial, speed, lateral error, online '
              'estimates'),
    'study': ('study', 'the chapter-5 programme with virtual subjects: drive, identify '
              '(delay study), report'),
}


class _HelpFormatter(argparse.HelpFormatter):
    """Shows each option's default, unless its help says it already or there is none."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ''
        default = action.default
        if ('default' in text.lower() or '%(default)' in text or not action.option_strings
                or default in (None, False, True, argparse.SUPPRESS) or default == []):
            return text
        return f'{text} (default: %(default)s)'


class _Parser(argparse.ArgumentParser):
    """driver-sim's parsers, sub-commands' included (argparse makes those of the class of
    their parent): defaults shown in ``--help``."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault('formatter_class', _HelpFormatter)
        super().__init__(*args, **kwargs)


class _VersionAction(argparse.Action):
    """``--version``: the package version and git revision (`provenance.software_version`,
    what results stores record), found only when asked."""

    def __init__(self, option_strings: list[str], dest: str = argparse.SUPPRESS,
                 **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, *args: Any) -> None:
        from driver_sim.provenance import software_version

        print(software_version())
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every sub-command."""
    parser = _Parser(
        prog='driver-sim', description='Driver-in-the-loop simulation and identification of '
        'driver steering (Odhams 2006).')
    parser.add_argument('--debug', action='store_true', help='show tracebacks on errors')
    parser.add_argument('--version', action=_VersionAction,
                        help='print the version and git revision, and exit')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for name, (module, help_text) in COMMANDS.items():
        mod = importlib.import_module(f'driver_sim.cli.{module}')
        p = sub.add_parser(name, help=help_text, description=mod.__doc__.splitlines()[0]
                           if mod.__doc__ else help_text)
        p.add_argument('--debug', action='store_true', help=argparse.SUPPRESS)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``driver-sim``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('always', DriverSimWarning)
            warnings.formatwarning = _one_line_warning  # type: ignore[assignment]
            return int(args._run(args))
    except (DriverSimError, OSError) as err:
        if args.debug:
            raise
        print(f'driver-sim {args.command}: error: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'driver-sim {args.command}: interrupted', file=sys.stderr)
        return 130


def _one_line_warning(message, category, filename, lineno, line=None):  # type: ignore[no-untyped-def]
    return f'warning: {message}\n'


if __name__ == '__main__':
    sys.exit(main())
