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
- :data:`PENDING`: codes some files still break (see ``docs/packaging.md`` for the count); the
  fix is mechanical (D413: one blank line before the closing quotes of a docstring that ends
  with a section) and waits for the files' owners. Remove a code from the set once it passes.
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
PENDING = ('D413', 'D417')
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


def test_docstrings_follow_the_ament_pep257_rules():
    files = python_files()
    assert len(files) > 50, files
    errors = pep257_errors(files, AMENT_IGNORE + FALSE_POSITIVES + PENDING)
    assert not errors, (f'{len(errors)} docstring(s) break the ament_pep257 rules (run '
                        f'pydocstyle --ignore={",".join(AMENT_IGNORE + FALSE_POSITIVES)}):\n'
                        + '\n'.join(errors[:60]))
