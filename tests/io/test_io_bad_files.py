"""Every broken file under bad/ fails with an InputError naming the file, line and fault.

Each file starts with `# expect: line N: fragment` (or `# expect: fragment`) lines.
"""

import re
from pathlib import Path

import pytest

from codesign_ocp.errors import InputError
from codesign_ocp.io import load_problem

BAD = sorted((Path(__file__).parent / "bad").glob("*.yaml"))


def expectations(path: Path) -> list[tuple[int | None, str]]:
    out = []
    for line in path.read_text().splitlines():
        if line.startswith("# expect:"):
            m = re.match(r"# expect: (?:line (\d+): )?(.*)$", line)
            out.append((int(m.group(1)) if m.group(1) else None, m.group(2)))
    return out


def test_corpus_is_large_enough():
    assert len(BAD) >= 30
    assert all(expectations(p) for p in BAD)


@pytest.mark.parametrize("path", BAD, ids=lambda p: p.stem)
def test_bad_file(path):
    with pytest.raises(InputError) as err:
        load_problem(path)
    text = str(err.value)
    assert "\n" not in text
    assert text.startswith(f"{path}:")
    for line, fragment in expectations(path):
        assert fragment in text
        if line is not None:
            assert err.value.line == line, text
            assert text.startswith(f"{path}:{line}: ")
