"""The README's Python example runs as written (it is the first code a user copies), and CI
installs and tests as the README says."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"
CI = README.parent / ".ci" / "run"


def setup_commands() -> list[str]:
    """The command lines of the README's "Set up on a fresh machine" block."""
    text = README.read_text()
    setup = re.search(r"## Set up on a fresh machine.*?```bash\n(.*?)```", text, flags=re.S).group(
        1
    )
    return [ln for ln in setup.splitlines() if ln.strip()]


def test_readme_python_example_runs(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "README has no Python example"
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        exec(compile(code, str(README), "exec"), {"__name__": "readme"})


def test_readme_first_screen_has_the_two_setup_commands():
    lines = setup_commands()
    assert len(lines) == 2
    assert lines[0].endswith("airship-casadi figures --out figures")
    assert lines[1].endswith("python -m pytest -q -n auto")
    ci = CI.read_text()
    assert 'pip install ".[test]"' in ci and "python -m pytest -q -n auto" in ci


def test_ci_installs_and_tests_as_the_readme_says():
    """CI's first install of the package is the README's; after it CI only adds extras of the
    package (the documentation build's), and it closes with the README's test command."""
    *_, install, test = (step.strip() for step in setup_commands()[1].split("&&"))
    commands = [ln.strip() for ln in CI.read_text().splitlines()]
    commands = [ln for ln in commands if ln and not ln.startswith("#")]
    installs = [ln for ln in commands if ln.startswith("python -m pip install ")]
    installs = [ln for ln in installs if "--upgrade pip" not in ln]
    assert installs[0] == f"python -m {install}"
    assert all(re.fullmatch(r'python -m pip install "\.\[\w+\]"', ln) for ln in installs[1:])
    assert commands[-1] == test


def test_every_readme_picture_is_made_by_the_image_script():
    """The README's pictures exist and tools/readme_images.py regenerates each of them."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "readme_images", README.parent / "tools" / "readme_images.py"
    )
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    shown = re.findall(r"!\[[^\]]*\]\(docs/images/([^)]+)\)", README.read_text())
    assert shown, "the README shows no picture"
    for name in shown:
        assert name in tool.PICTURES, f"{name} is not made by tools/readme_images.py"
        assert (README.parent / "docs" / "images" / name).is_file()
