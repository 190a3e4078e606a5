# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The documentation stands on its own and says what the code does.

README.md and docs/*.md: the vendored INTERFACE.md is the project's, every relative link and
anchor resolves, the node's parameter table is :data:`ride7dof_ros.ros.config.PARAMETERS`,
every documented constant (written `` `NAME` = value ``) is the code's, and README.md names
every ``ride7dof`` sub-command and every part of the package. (The examples run in
``test_packaging.py``.)
"""

from __future__ import annotations

import ast
import operator
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / 'ride7dof_ros'
README = ROOT / 'README.md'
DOCS = ROOT / 'docs'
#: The contract as the project keeps it: beside the repository (CI clones into another folder
#: with a copy of shared/ next to it).
SHARED_INTERFACE = ROOT.parent / 'shared' / 'INTERFACE.md'
#: A Markdown link or image target: ``](target)``, with an optional ``"title"``; a target
#: broken over two lines is caught as one with white space in it.
LINK = re.compile(r'\]\(\s*<?([^)>]*?)>?(?:\s+"[^"]*")?\s*\)')
#: A documented constant: `` `NAME` = number``.
CONSTANT = re.compile(r'`([A-Z][A-Z0-9_]{2,})` = (-?[0-9][0-9_.eE+-]*)')
_OPERATORS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
              ast.Div: operator.truediv, ast.Pow: operator.pow, ast.USub: operator.neg}


def _pages() -> list[Path]:
    return [README, *sorted(DOCS.glob('*.md'))]


def _prose(text: str) -> str:
    """Return ``text`` without fenced code blocks and inline code (links there are examples)."""
    text = re.sub(r'^(```|~~~).*?^\1[^\n]*$', '', text, flags=re.S | re.M)
    return re.sub(r'`[^`\n]*`', '', text)


def _slug(heading: str) -> str:
    """Return the anchor GitHub gives a heading."""
    return re.sub(r'[^\w\- ]', '', heading.strip().lower()).replace(' ', '-')


def _anchors(page: Path) -> set[str]:
    text = re.sub(r'^(```|~~~).*?^\1[^\n]*$', '', page.read_text(), flags=re.S | re.M)
    return {_slug(m.group(1)) for m in re.finditer(r'^#{1,6}\s+(.+?)\s*#*\s*$', text, re.M)}


def test_interface_is_vendored_and_matches_the_shared_copy():
    vendored = DOCS / 'INTERFACE.md'
    assert vendored.is_file(), f'{vendored} is missing: copy it from ../shared/INTERFACE.md'
    assert vendored.read_text().startswith('# ride7dof_ros')
    if not SHARED_INTERFACE.is_file():
        pytest.skip(f'no {SHARED_INTERFACE} beside the repository to compare with')
    assert vendored.read_bytes() == SHARED_INTERFACE.read_bytes(), (
        f'docs/INTERFACE.md differs from {SHARED_INTERFACE}; update the copy: '
        f'cp {SHARED_INTERFACE} docs/INTERFACE.md')


def test_every_relative_link_points_to_a_file_that_exists():
    broken, checked = [], 0
    for page in _pages():
        for target in LINK.findall(_prose(page.read_text())):
            if re.match(r'[a-z][a-z0-9+.-]*:', target):  # https:, mailto: ...
                continue
            if not target or re.search(r'\s', target):
                broken.append(f'{page.relative_to(ROOT)}: ]({target}) (empty or broken over '
                              f'lines)')
                continue
            path_part, _, anchor = target.partition('#')
            path = (page.parent / path_part).resolve() if path_part else page
            checked += 1
            if not path.exists():
                broken.append(f'{page.relative_to(ROOT)}: {target} (no {path})')
            elif anchor and path.suffix == '.md' and anchor not in _anchors(path):
                broken.append(f'{page.relative_to(ROOT)}: {target} (no heading #{anchor} in '
                              f'{path.relative_to(ROOT)})')
    assert not broken, 'broken links:\n' + '\n'.join(broken)
    assert checked >= 20, f'only {checked} relative links found: is the link pattern right?'


def test_link_checker_sees_a_broken_link(tmp_path):
    # The pattern and the anchor rule catch what they are meant to catch.
    text = ('See [a](missing.md), [![img](pic.png)](docs/x.md#y) and `[code](not/a/link)`,\n'
            '[t](page.md "title"), [cut](docs/x.md#two-\nlines).\n```sh\n[also](code)\n```\n')
    assert LINK.findall(_prose(text)) == ['missing.md', 'pic.png', 'docs/x.md#y', 'page.md',
                                          'docs/x.md#two-\nlines']
    assert _slug('The node `ride7dof_sim`: operations manual') == \
        'the-node-ride7dof_sim-operations-manual'
    assert _slug('Offline: simulate, emulate, gap, repair') == \
        'offline-simulate-emulate-gap-repair'


def _default_text(value) -> str:
    if isinstance(value, (list, tuple)):
        shown = ', '.join(repr(float(x)) for x in value[:3])
        return f'[{shown}{", ..." if len(value) > 3 else ""}]'
    return str(value)


def _parameter_rows() -> list[tuple[str, str, str]]:
    text = (DOCS / 'node.md').read_text()
    section = text.split('\n## Parameters\n', 1)[1].split('\n## ', 1)[0]
    rows = []
    for line in section.splitlines():
        found = re.fullmatch(r'\| `([^`]+)` \| `([^`]*)` \| (.*) \|', line.strip())
        if found:
            rows.append(found.groups())
    return rows


def test_node_parameter_table_is_the_parameter_list():
    from ride7dof_ros.ros.config import PARAMETERS

    expected = [(spec.name, _default_text(spec.default), spec.description)
                for spec in PARAMETERS]
    documented = _parameter_rows()
    if documented != expected:
        want = '\n'.join(f'| `{n}` | `{d}` | {m} |' for n, d, m in expected
                         if (n, d, m) not in documented)
        gone = [n for n, _, _ in documented if n not in {e[0] for e in expected}]
        pytest.fail('docs/node.md "## Parameters" differs from ros.config.PARAMETERS '
                    f'(same order); rows to add or correct:\n{want}\nrows to remove: {gone}')


def _number(node: ast.AST):
    """Return the value of a numeric constant expression, or None."""
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
            and not isinstance(node.value, bool):
        return node.value
    if isinstance(node, ast.UnaryOp) and type(node.op) in _OPERATORS:
        value = _number(node.operand)
        return None if value is None else _OPERATORS[type(node.op)](value)
    if isinstance(node, ast.BinOp) and type(node.op) in _OPERATORS:
        left, right = _number(node.left), _number(node.right)
        return None if left is None or right is None else _OPERATORS[type(node.op)](left, right)
    return None


def _code_constants() -> dict[str, set[float]]:
    """Return every module-level numeric constant of the package, by name."""
    found: dict[str, set[float]] = {}
    for path in PACKAGE.rglob('*.py'):
        for node in ast.parse(path.read_text(), filename=str(path)).body:
            if isinstance(node, ast.AnnAssign) and node.value is not None:
                targets, value = [node.target], node.value
            elif isinstance(node, ast.Assign):
                targets, value = node.targets, node.value
            else:
                continue
            number = _number(value)
            for target in targets:
                if isinstance(target, ast.Name) and number is not None:
                    found.setdefault(target.id, set()).add(float(number))
    return found


def test_documented_constants_are_the_code_values():
    constants = _code_constants()
    wrong, seen = [], 0
    for page in _pages():
        for name, value in CONSTANT.findall(page.read_text()):
            seen += 1
            documented = float(value.replace('_', '').rstrip('.'))
            if name not in constants:
                wrong.append(f'{page.relative_to(ROOT)}: `{name}` is no module-level constant '
                             f'of ride7dof_ros')
            elif documented not in constants[name]:
                wrong.append(f'{page.relative_to(ROOT)}: `{name}` = {value}, but the code has '
                             f'{sorted(constants[name])}')
    assert not wrong, '\n'.join(wrong)
    assert seen >= 5, f'only {seen} documented constants found: is the pattern right?'


def test_readme_names_every_subcommand():
    from ride7dof_ros.cli import COMMANDS

    text = README.read_text()
    missing = [name for name in COMMANDS if f'ride7dof {name}' not in text]
    assert not missing, f'README.md does not show these ride7dof sub-commands: {missing}'


def test_readme_module_map_names_every_part_of_the_package():
    text = README.read_text()
    section = text.split('\n## Module map\n', 1)[1].split('\n## ', 1)[0]
    parts = [f'`{p.parent.name}/`' for p in sorted(PACKAGE.glob('*/__init__.py'))]
    parts += [f'`{p.name}`' for p in sorted(PACKAGE.glob('*.py')) if p.name != '__init__.py']
    missing = [part for part in parts if part not in section]
    assert not missing, f'the module map of README.md lacks {missing}'


def test_test_catalogue_names_every_test_file():
    text = (DOCS / 'testing.md').read_text()
    missing = [path.name for path in sorted((ROOT / 'test').glob('test_*.py'))
               if f'test/{path.name}' not in text]
    assert not missing, f'docs/testing.md does not say what these test files show: {missing}'
