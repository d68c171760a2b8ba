"""Every command of README.md (its shell blocks, and inline code that starts with ``python``,
``make`` or ``torchrun``) and of the docs pages' shell blocks is exercised: a script's or
train.py's command line composes with its arguments exactly as the script would check it before
running (:func:`dlc.cli.check_command_line`: every override, every ``-m`` value, the output
folder), and ``make`` targets are the Makefile's (``make demo`` runs the demo, ``make test``
this suite)."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from dlc.cli import check_command_line
from dlc.config_path import config_dir

REPO = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"^```(?:bash|sh|shell)\n(.*?)^```", re.S | re.M)
SCRIPT_MAIN = re.compile(r"script_main\(\s*\"(\w+)\"")
INLINE = re.compile(r"(?<!`)`((?:python|make|torchrun)\s[^`]+)`(?!`)")


def block_commands(markdown: str) -> list[str]:
    """The command lines of the shell blocks: continuations joined, comments dropped."""
    out = []
    for block in BLOCK.findall(markdown):
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words:
                out.append(shlex.join(words))
    return out


def commands(markdown: str) -> list[str]:
    """The command lines of the shell blocks, then the inline ones of the prose (a span may
    wrap over lines)."""
    out = block_commands(markdown)
    for span in INLINE.findall(BLOCK.sub("", markdown)):
        out.append(shlex.join(shlex.split(span.replace("\n", " "))))
    return list(dict.fromkeys(out))


README_COMMANDS = commands((REPO / "README.md").read_text())
#: the shell blocks of docs/*.md (their inline code includes templates such as ``dataset=...``)
DOCS_COMMANDS = [
    f"{page.name}: {command}"
    for page in sorted((REPO / "docs").glob("*.md"))
    for command in block_commands(page.read_text())
]


def make_targets() -> set[str]:
    text = (REPO / "Makefile").read_text()
    return set(re.findall(r"^([\w-]+):", text, re.M))


def check(words: list[str]) -> None:
    """Compose one command line as its script does before it runs (raises on a bad one)."""
    if words[0] == "torchrun":  # torchrun [its options] train.py ...
        words = ["python", *words[next(i for i, w in enumerate(words) if w.endswith(".py")) :]]
    assert words[0] == "python", f"no check for {shlex.join(words)}: add one here"
    script, args = words[1], words[2:]
    if script == "scripts/finetune_recording.py":  # train.py loopnet with its experiment
        script, args = "train.py", ["loopnet", "experiment=finetune_recording", *args]
    if script == "train.py":
        root = config_dir()
        task, *overrides = args
        assert (root / "train" / task / "train.yaml").is_file(), task
        overrides.append(f"hydra.searchpath=[file://{root}]")
        check_command_line(str(root / "train" / task), "train", overrides)
        return
    found = SCRIPT_MAIN.search((REPO / script).read_text())
    assert found, f"{script} is not a Hydra main of dlc.cli.script_main"
    check_command_line(str(config_dir()), found[1], args)


def test_the_readme_has_the_commands_a_user_runs_first():
    first = {c.split()[0] + " " + c.split()[1] for c in README_COMMANDS}
    assert {"make demo", "make test", "python scripts/inspect_data.py",
            "python scripts/run_slam.py", "python train.py"} <= first  # fmt: skip


@pytest.mark.parametrize("command", README_COMMANDS)
def test_every_readme_command_composes(command, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # out_dir=runs/... is checked for writing, here
    words = shlex.split(command)
    if words[0] == "make":
        assert words[1:] and set(words[1:]) <= make_targets(), command
        return
    check(words)


@pytest.mark.parametrize("entry", DOCS_COMMANDS)
def test_every_docs_shell_command_composes(entry, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    words = shlex.split(entry.split(": ", 1)[1])
    if "hydra/launcher=submitit_slurm" in words:
        pytest.importorskip("hydra_plugins.hydra_submitit_launcher")  # the [slurm] extra
    check(words)


def test_a_bad_readme_command_would_fail(tmp_path, monkeypatch):
    from dlc.errors import ConfigError

    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match="dataset.nope"):
        check(["python", "scripts/run_slam.py", "dataset=kitti", "dataset.nope=1"])
    with pytest.raises(ConfigError, match="experiment=nope"):
        check(["python", "train.py", "denoise", "experiment=nope"])
    text = "```bash\nmake demo  # x\npython a.py \\\n    b=1\n```\nsay `python b.py\nc=2` and `x`\n"
    assert commands(text) == ["make demo", "python a.py b=1", "python b.py c=2"]
