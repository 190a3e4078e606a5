# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Docstrings, as ament_pep257 checks them in a ROS 2 package.

ament_pep257 runs pydocstyle with every check on but its ``ament`` convention's ignore list
(D100-D107: missing docstrings; D203, D212, D404); that is stricter than the ``pep257``
convention flake8-docstrings applies through ``setup.cfg``: it adds D213 (the summary on the
second line, the house style), D214-D215 and D405-D411 (section layout), D413 (a blank line
after the last section), D415-D417. Two sets stay off here, each for a stated reason:

- :data:`FALSE_POSITIVES`: D402 mistakes a unit after a word for a call (``heights (m)`` in
  ``heights``'s docstring reads as ``heights(``); ``setup.cfg`` turns it off for flake8 too;
- :data:`PENDING`: per file, the codes it still breaks (D413: one blank line before the closing
  quotes of a docstring that ends with a section; D417: a parameter its Parameters section
  leaves out). The fix is mechanical and waits for the files' owners; every other file passes
  both, and an entry that passes fails the test until it is removed (``python
  test/test_pep257.py`` prints the set as the files stand).
"""

from __future__ import annotations

from pathlib import Path

from pydocstyle import check
from pydocstyle.config import ConfigurationParser
from pydocstyle.violations import conventions, Error
from test_copyright import python_files

ROOT = Path(__file__).resolve().parents[1]
#: ament_pep257's ``ament`` convention (ament_lint, ament_pep257/main.py, ``_ament_ignore``).
AMENT_IGNORE = ('D100', 'D101', 'D102', 'D103', 'D104', 'D105', 'D106', 'D107', 'D203', 'D212',
                'D404')
FALSE_POSITIVES = ('D402',)
#: Codes that a file still breaks, by path from the root; nowhere else.
PENDING: dict[str, tuple[str, ...]] = {
    'bench/cases.py': ('D413',),
    'bench/gap_benchmark.py': ('D413',),
    'examples/rig_quarter/rig_files.py': ('D413',),
    'ride7dof_ros/commands/figures.py': ('D413',),
    'ride7dof_ros/commands/gap.py': ('D413',),
    'ride7dof_ros/commands/simulate.py': ('D413',),
    'ride7dof_ros/commands/validate.py': ('D413',),
    'ride7dof_ros/core/comfort.py': ('D413',),
    'ride7dof_ros/core/control.py': ('D413',),
    'ride7dof_ros/core/effects.py': ('D413',),
    'ride7dof_ros/core/layout.py': ('D413',),
    'ride7dof_ros/core/limits.py': ('D413',),
    'ride7dof_ros/core/model.py': ('D413',),
    'ride7dof_ros/core/paper.py': ('D413',),
    'ride7dof_ros/core/plant.py': ('D413',),
    'ride7dof_ros/core/road.py': ('D413',),
    'ride7dof_ros/core/scenario.py': ('D413',),
    'ride7dof_ros/core/sensors.py': ('D413',),
    'ride7dof_ros/core/simulation.py': ('D413',),
    'ride7dof_ros/core/trace.py': ('D413',),
    'ride7dof_ros/core/vehicle.py': ('D413',),
    'ride7dof_ros/demo.py': ('D413',),
    'ride7dof_ros/diagnosis/calibration.py': ('D413',),
    'ride7dof_ros/diagnosis/candidates.py': ('D413', 'D417'),
    'ride7dof_ros/diagnosis/localization.py': ('D413',),
    'ride7dof_ros/diagnosis/metrics.py': ('D413', 'D417'),
    'ride7dof_ros/diagnosis/pipeline.py': ('D413',),
    'ride7dof_ros/diagnosis/plant.py': ('D413',),
    'ride7dof_ros/diagnosis/repeats.py': ('D413',),
    'ride7dof_ros/diagnosis/report.py': ('D413',),
    'ride7dof_ros/diagnosis/selection.py': ('D413',),
    'ride7dof_ros/emulator/effects.py': ('D413',),
    'ride7dof_ros/emulator/labels.py': ('D413',),
    'ride7dof_ros/emulator/testvehicle.py': ('D413',),
    'ride7dof_ros/errors.py': ('D413',),
    'ride7dof_ros/io/cdr.py': ('D413',),
    'ride7dof_ros/io/feed.py': ('D413',),
    'ride7dof_ros/io/modelfile.py': ('D413',),
    'ride7dof_ros/io/recording.py': ('D413',),
    'ride7dof_ros/io/repair.py': ('D413',),
    'ride7dof_ros/ros/controller.py': ('D413',),
}
#: As the pydocstyle command line (and flake8-docstrings): D401 skips ``@property`` getters.
PROPERTIES = set(ConfigurationParser.DEFAULT_PROPERTY_DECORATORS.split(','))


def pep257_errors(paths: list[str], ignore: tuple[str, ...]) -> list[str]:
    """Return pydocstyle's findings on ``paths`` (relative to the root), one line each."""
    lines = []
    for result in check([str(ROOT / path) for path in paths], ignore=list(ignore),
                        property_decorators=PROPERTIES):
        if isinstance(result, Error):
            name = Path(result.filename).relative_to(ROOT)
            lines.append(f'{name}:{result.line}: {result.code} {result.short_desc}')
        else:  # a file pydocstyle cannot parse
            lines.append(f'{result}')
    return lines


def check_paths(paths: list[Path], ignore: tuple[str, ...]) -> list[str]:
    """Return pydocstyle's findings on absolute ``paths``, one line each."""
    return [f'{result.filename}:{result.line}: {result.code} {result.short_desc}'
            for result in check([str(path) for path in paths], ignore=list(ignore),
                                property_decorators=PROPERTIES)
            if isinstance(result, Error)]


def test_the_ament_rules_catch_what_flake8_docstrings_lets_through(tmp_path):
    # A summary on the first line of a multi-line docstring (D213) and a section without a
    # blank line after it (D413): the pep257 convention passes both, ament's rules do not.
    (tmp_path / 'sample.py').write_text(
        'def f(x):\n    """Return x.\n\n    Parameters\n    ----------\n    x : float\n'
        '        A value.\n    """\n    return x\n')
    found = [line.split(': ', 1)[1].split()[0]
             for line in check_paths([tmp_path / 'sample.py'], AMENT_IGNORE)]
    assert sorted(found) == ['D213', 'D413'], found
    pep257 = {result.code for result in check([str(tmp_path / 'sample.py')],
                                              select=list(conventions.pep257))
              if isinstance(result, Error)}
    assert not pep257 & {'D213', 'D413'}, pep257


def _code(error: str) -> tuple[str, str]:
    """Return the path and the code of one line of :func:`pep257_errors`."""
    return error.split(':', 1)[0], error.split(': ', 1)[1].split()[0]


def test_docstrings_follow_the_ament_pep257_rules():
    files = python_files()
    assert len(files) > 50, files
    found = pep257_errors(files, AMENT_IGNORE + FALSE_POSITIVES)
    errors = [e for e in found if _code(e)[1] not in PENDING.get(_code(e)[0], ())]
    assert not errors, (f'{len(errors)} docstring(s) break the ament_pep257 rules (run '
                        f'pydocstyle --ignore={",".join(AMENT_IGNORE + FALSE_POSITIVES)}):\n'
                        + '\n'.join(errors[:60]))
    broken = {_code(e) for e in found}
    passing = sorted(f'{path}: {code}' for path, codes in PENDING.items() for code in codes
                     if (ROOT / path).exists() and (path, code) not in broken)
    assert not passing, f'these pass now; remove them from PENDING: {passing}'


def _pending_now() -> dict[str, tuple[str, ...]]:
    """Return the codes of :data:`PENDING` that each file breaks today."""
    found: dict[str, set[str]] = {}
    for error in pep257_errors(python_files(), AMENT_IGNORE + FALSE_POSITIVES):
        path, code = _code(error)
        found.setdefault(path, set()).add(code)
    return {path: tuple(sorted(codes)) for path, codes in sorted(found.items())}


if __name__ == '__main__':  # print PENDING as the files stand
    print('PENDING: dict[str, tuple[str, ...]] = {')
    for path, codes in _pending_now().items():
        print(f'    {path!r}: {codes!r},')
    print('}')
