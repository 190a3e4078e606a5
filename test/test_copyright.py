# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Licence headers, as ament_copyright checks them in a ROS 2 package.

Every Python file git tracks (or would track: untracked and not ignored) under the package,
the tests, the benchmarks and the examples, and ``setup.py``, opens with a ``Copyright <year>
<holder>`` line and ``SPDX-License-Identifier: Apache-2.0``; ``LICENSE`` holds the Apache-2.0
text, and ``package.xml`` and ``setup.py`` name the same licence.
"""

from __future__ import annotations

import re
import subprocess
import xml.etree.ElementTree as ElementTree
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ('ride7dof_ros/', 'test/', 'bench/', 'examples/')
LICENSE_ID = 'Apache-2.0'
#: The header must sit in the first lines (ament_copyright reads the file's opening comment).
HEAD_LINES = 5
COPYRIGHT = re.compile(r'^# Copyright (19|20)\d\d(-(19|20)\d\d)? \S.*$')
SPDX = f'# SPDX-License-Identifier: {LICENSE_ID}'
#: Phrases of the Apache License 2.0 text, in order: its title, the nine sections, its end.
APACHE_PHRASES = (
    'Apache License', 'Version 2.0, January 2004', '1. Definitions.',
    '2. Grant of Copyright License.', '3. Grant of Patent License.', '4. Redistribution.',
    '5. Submission of Contributions.', '6. Trademarks.', '7. Disclaimer of Warranty.',
    '8. Limitation of Liability.', '9. Accepting Warranty or Additional Liability.',
    'END OF TERMS AND CONDITIONS')


def _git_files(*args: str) -> list[str]:
    result = subprocess.run(['git', 'ls-files', *args], cwd=ROOT, capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, f'git ls-files {" ".join(args)} failed: {result.stderr}'
    return result.stdout.splitlines()


def python_files() -> list[str]:
    """
    Return the Python files the licence rule covers, relative to the repository root.

    Tracked files and untracked ones that ``.gitignore`` does not exclude, so a file another
    engineer has just created is checked before its first commit.
    """
    names = set(_git_files()) | set(_git_files('--others', '--exclude-standard'))
    return sorted(name for name in names
                  if name.endswith('.py') and (ROOT / name).is_file()
                  and (name == 'setup.py' or name.startswith(FOLDERS)))


def header_problems(text: str) -> list[str]:
    """Return what the licence header of a file's ``text`` lacks (empty when it is right)."""
    head = text.splitlines()[:HEAD_LINES]
    problems = []
    if not any(COPYRIGHT.match(line) for line in head):
        problems.append('no "# Copyright <year> <holder>" line')
    if SPDX not in (line.rstrip() for line in head):
        problems.append(f'no "{SPDX}" line')
    return problems


def test_the_file_list_covers_the_package_tests_and_benchmarks():
    files = python_files()
    for needed in ('setup.py', 'ride7dof_ros/__init__.py', 'ride7dof_ros/errors.py',
                   'test/test_copyright.py', 'bench/offline.py'):
        assert needed in files, f'{needed} missing from the checked files'
    assert not [name for name in files if name.startswith(('.venv/', 'build/', 'install/'))]


def test_header_check_tells_a_good_header_from_bad_ones():
    good = f'# Copyright 2026 The ride7dof_ros authors\n{SPDX}\n\n"""Doc."""\n'
    assert header_problems(good) == []
    assert header_problems('"""Doc."""\n') == [
        'no "# Copyright <year> <holder>" line', f'no "{SPDX}" line']
    assert header_problems(f'# Copyright The authors\n{SPDX}\n')  # no year
    assert header_problems('# Copyright 2026 The authors\n# SPDX-License-Identifier: MIT\n')
    late = '\n' * HEAD_LINES + good  # a header below the file's opening lines does not count
    assert len(header_problems(late)) == 2


def test_every_python_file_has_a_copyright_and_spdx_header():
    bad = {}
    for name in python_files():
        problems = header_problems((ROOT / name).read_text(encoding='utf-8'))
        if problems:
            bad[name] = problems
    listing = '\n'.join(f'  {name}: {"; ".join(problems)}' for name, problems in bad.items())
    assert not bad, (
        f'{len(bad)} Python file(s) lack the licence header; start each with\n'
        f'  # Copyright 2026 The ride7dof_ros authors\n  {SPDX}\n{listing}')


def test_license_file_is_apache_2():
    path = ROOT / 'LICENSE'
    assert path.is_file(), 'LICENSE is missing: add the Apache-2.0 text'
    text = ' '.join(path.read_text(encoding='utf-8').split())
    position = 0
    for phrase in APACHE_PHRASES:
        found = text.find(phrase, position)
        assert found >= 0, (f'LICENSE is not the Apache-2.0 text: {phrase!r} missing or out '
                            f'of order')
        position = found + len(phrase)


def test_package_xml_and_setup_py_name_the_same_license():
    root = ElementTree.parse(ROOT / 'package.xml').getroot()
    licenses = [element.text.strip() for element in root.findall('license')]
    assert licenses == [LICENSE_ID], f'package.xml <license> is {licenses}, not [{LICENSE_ID!r}]'
    setup = (ROOT / 'setup.py').read_text(encoding='utf-8')
    assert f"license='{LICENSE_ID}'" in setup, f"setup.py lacks license='{LICENSE_ID}'"
