"""The README is a guide of at most 300 lines, and every relative link in it and in docs/ leads to a file."""

import re

from .conftest import REPO

LINK = re.compile(r'\]\(([^)#\s]+)(?:#[^)]*)?\)')


def test_the_readme_is_a_guide_of_at_most_300_lines():
    lines = (REPO / 'README.md').read_text().split('\n')
    assert len(lines) <= 300, len(lines)
    headings = [line for line in lines if line.startswith('## ')]
    for needed in ('## Set-up: two commands', '## Running the nodes', '## Analysing a bag'):
        assert needed in headings, headings
    assert any(line.startswith('| `uav_payload/state`') for line in lines)  # the topic table, the contract


def test_every_relative_link_leads_to_a_file():
    pages = [REPO / 'README.md', *sorted((REPO / 'docs').glob('*.md'))]
    broken = []
    for page in pages:
        for target in LINK.findall(page.read_text()):
            if '://' in target:
                continue
            if not (page.parent / target).exists():
                broken.append((page.name, target))
    assert not broken, broken
    linked = set(LINK.findall((REPO / 'README.md').read_text()))
    unlinked = [p.name for p in pages[1:] if f'docs/{p.name}' not in linked]
    assert not unlinked, unlinked  # every page of docs/ is reachable from the README
