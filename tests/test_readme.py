"""The README's Python example runs as written (it is the first code a user copies)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "README has no Python example"
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        exec(compile(code, str(README), "exec"), {"__name__": "readme"})


def test_readme_first_screen_has_the_two_setup_commands():
    text = README.read_text()
    setup = re.search(r"## Set up on a fresh machine.*?```bash\n(.*?)```", text, flags=re.S).group(
        1
    )
    lines = [ln for ln in setup.splitlines() if ln.strip()]
    assert len(lines) == 2
    assert lines[0].endswith("airship-casadi figures --out figures")
    assert lines[1].endswith("python -m pytest -q")
    ci = (README.parent / ".ci" / "run").read_text()
    assert 'pip install ".[test]"' in ci and "python -m pytest -q" in ci
