# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The ``ride7dof`` command line: offline tools that never import rclpy.

Each sub-command lives in its own module under :mod:`ride7dof_ros.commands`, which provides
``add_arguments(parser)`` and ``run(args) -> int``; modules are imported only when their
command runs. Errors raised on purpose (:class:`~ride7dof_ros.errors.Ride7dofError`) end the
program with one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from ride7dof_ros.errors import Ride7dofError

#: Sub-command name to (module, one-line help).
COMMANDS = {
    'simulate': ('ride7dof_ros.commands.simulate',
                 'simulate a scenario offline and write its recording'),
    'emulate': ('ride7dof_ros.commands.emulate',
                'write the recording of a test vehicle with hidden unmodelled effects'),
    'gap': ('ride7dof_ros.commands.gap',
            'diagnose the gap between recordings and the model'),
    'validate': ('ride7dof_ros.commands.validate',
                 'score a model file on recordings it was not fitted on (NRMSE, noise floor)'),
    'repair': ('ride7dof_ros.commands.repair',
               "rebuild a killed recording's metadata so that rosbags reads it"),
    'figures': ('ride7dof_ros.commands.figures',
                "draw the seed's Figs. 2-5 (pitch test) from recordings, with the paper's axes"),
    'import': ('ride7dof_ros.commands.imports',
               'turn measured files (CSV, LVM, MAT, MDF4) into a recording, by an import map'),
    'sweep': ('ride7dof_ros.commands.sweep',
              'run a ride-comfort study (speed, road, suspension setting) on Dask'),
    'fleet': ('ride7dof_ros.commands.fleet',
              "diagnose many vehicles' recording sets (one gap per entry) on Dask"),
}


def build_parser(argv: Sequence[str]) -> argparse.ArgumentParser:
    """Return the parser, with the arguments of the command named in ``argv`` loaded."""
    parser = argparse.ArgumentParser(prog='ride7dof', description=__doc__.split('\n')[1])
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for name, (module_name, help_text) in COMMANDS.items():
        command = sub.add_parser(name, help=help_text, description=help_text)
        if name in argv:
            module = importlib.import_module(module_name)
            module.add_arguments(command)
            command.set_defaults(run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``ride7dof`` command line and return its exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(argv).parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except Ride7dofError as err:
        # One line, even when the error quotes a multi-line message (a YAML parser's).
        print(f'ride7dof {args.command}: error: {" ".join(str(err).split())}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'ride7dof {args.command}: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
