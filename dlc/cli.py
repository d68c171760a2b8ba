"""The one entry of every script and ``train.py``: check the command line, run the Hydra main,
and report what a user can fix in one line.

A user-caused error (:class:`~dlc.errors.DlcError`, also when Hydra wraps it while it
instantiates a target; a bad override; an output folder that cannot be made; an OS error on a
named file) ends the process with one line on stderr, ``error: <what>: <problem and the fix>``,
and exit status :data:`EXIT_USER_ERROR`. ``DLC_DEBUG=1`` shows the full traceback instead.
"""

from __future__ import annotations

import importlib
import os
import re
import sys
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import hydra
from hydra import compose, initialize_config_dir
from hydra._internal.utils import get_args_parser
from hydra.core.hydra_config import HydraConfig
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import (
    HydraException,
    InstantiationException,
    MissingConfigException,
    OverrideParseException,
)
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import ConfigAttributeError, ConfigKeyError, OmegaConfBaseException

from dlc.config_path import config_dir
from dlc.errors import ConfigError, DlcError

#: exit status of a user-caused error (bad input, bad setting), as argparse uses it
EXIT_USER_ERROR = 2
#: the environment variable that turns the one-line errors back into full tracebacks
DEBUG_ENV = "DLC_DEBUG"
GRAMMAR_URL = "https://hydra.cc/docs/advanced/override_grammar/basic/"

Job = Callable[[DictConfig], object]


def debug() -> bool:
    """True when ``DLC_DEBUG`` is set to anything but empty or ``0``."""
    return os.environ.get(DEBUG_ENV, "") not in ("", "0")


def choice(group: str) -> str | None:
    """The option of config ``group`` the running Hydra job composed (``dataset`` -> ``kitti``)."""
    return HydraConfig.get().runtime.choices.get(group)


def deferred(target: str) -> Job:
    """The job ``module:function`` (e.g. ``dlc.eval.denoise_benchmark:run``), imported only
    when it runs, after ``OMP_NUM_THREADS`` is set from ``cfg.threads``: numpy and torch size
    their thread pools when they load, so a benchmark's thread count must come first."""
    module, _, name = target.partition(":")

    def job(cfg: DictConfig) -> object:
        os.environ.setdefault("OMP_NUM_THREADS", str(cfg.threads))
        return getattr(importlib.import_module(module), name)(cfg)

    return job


def one_line(text: str) -> str:
    """``text`` with its lines joined by ``; `` (Hydra's and YAML's messages span lines)."""
    return "; ".join(part.strip() for part in str(text).splitlines() if part.strip())


def user_error(err: BaseException) -> str | None:
    """The message to show for ``err`` when a user can fix it, else None (a bug: traceback).

    Walks ``__cause__`` / ``__context__`` (Hydra raises ``InstantiationException`` from the
    target's error): a :class:`DlcError` wins, then an ``OSError`` naming a file, then a
    target given a keyword it does not take (an override added a key).
    """
    chain, seen, e = [], set(), err
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        chain.append(e)
        e = e.__cause__ or e.__context__
    for e in chain:
        if isinstance(e, DlcError):
            return str(e)
    for e in chain:
        if isinstance(e, OSError) and e.filename is not None:
            return f"{e.filename}: {e.strerror or e}"
    for outer, inner in zip(chain, chain[1:], strict=False):
        if isinstance(outer, InstantiationException) and _bad_keyword(inner):
            key = re.search(r"full_key: (\S+)", str(outer))
            return f"{key[1] if key else 'config'}: {inner}; remove that setting or fix its name"
    return None


def _bad_keyword(err: BaseException) -> bool:
    """A target given a keyword it does not take (``+dataset.foo=1``)."""
    return isinstance(err, TypeError) and "unexpected keyword argument" in str(err)


def fail(message: str) -> None:
    """Print ``error: message`` as one line on stderr and exit with :data:`EXIT_USER_ERROR`."""
    print(f"error: {one_line(message)}", file=sys.stderr)
    raise SystemExit(EXIT_USER_ERROR)


@contextmanager
def reported() -> Iterator[None]:
    """Run a block; a user-caused error ends the process through :func:`fail` (unless
    ``DLC_DEBUG``), anything else propagates with its traceback."""
    try:
        yield
    except Exception as err:
        message = None if debug() else user_error(err)
        if message is None:
            raise
        fail(message)


def _variants(overrides: list[str], multirun: bool) -> list[list[str]]:
    """Override lists to compose: the list itself, or with ``-m`` one per value of each
    sweep (the other sweeps at their first value), so every swept option is checked once."""
    parsed = OverridesParser.create().parse_overrides(overrides)
    sweeps = [i for i, o in enumerate(parsed) if multirun and o.is_sweep_override()]
    if not sweeps:
        return [overrides]
    values = {i: list(parsed[i].sweep_string_iterator()) for i in sweeps}
    first = [
        f"{o.get_key_element()}={values[i][0]}" if i in values else overrides[i]
        for i, o in enumerate(parsed)
    ]
    out = [first]
    for i in sweeps:
        for value in values[i][1:]:
            out.append([*first[:i], f"{parsed[i].get_key_element()}={value}", *first[i + 1 :]])
    return out


def check_folder(setting: str, folder: Path) -> None:
    """Raise :class:`ConfigError` when ``folder`` cannot be created or written (checked by
    creating and removing a temporary folder in its nearest existing ancestor)."""
    folder = folder.absolute()
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigError(
            f"{setting}={folder}: {existing} is a file, not a folder; set {setting} to a folder"
        )
    try:
        tempfile.TemporaryDirectory(dir=existing).cleanup()
    except OSError as err:
        raise ConfigError(
            f"{setting}={folder}: cannot write in {existing} ({err.strerror}); "
            f"set {setting} to a writable folder"
        ) from None


def _check_run_dir(cfg: DictConfig, multirun: bool) -> None:
    """The folder Hydra creates for the job (``hydra.run.dir`` or ``hydra.sweep.dir``)."""
    key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    try:
        folder = OmegaConf.select(cfg, key, throw_on_resolution_failure=True)
        out_dir = OmegaConf.select(cfg, "out_dir", default=None)
    except OmegaConfBaseException:
        return  # resolved by Hydra at run time only (e.g. ${hydra.job.name}): Hydra reports it
    if folder is not None:
        setting = "out_dir" if out_dir is not None and Path(out_dir) == Path(folder) else key
        check_folder(setting, Path(folder))


def check_command_line(config_path: str, config_name: str, argv: list[str],
                       check_cfg: Callable[[DictConfig], None] | None = None) -> None:  # fmt: skip
    """Compose ``config_name`` with the overrides of ``argv`` and check the output folder
    before Hydra runs the job, so that a bad override or folder is one :class:`ConfigError`.

    Command lines that only ask Hydra for help, info, shell completion or another config
    folder are left to Hydra.
    """
    args = get_args_parser().parse_args(argv)
    if args.help or args.hydra_help or args.info or args.shell_completion:
        return
    if args.config_path or args.config_dir or args.experimental_rerun:
        return
    try:
        variants = _variants(args.overrides, args.multirun)
        for overrides in variants:
            with initialize_config_dir(config_path, version_base="1.3"):
                cfg = compose(args.config_name or config_name, overrides, return_hydra_config=True)
            _check_run_dir(cfg, args.multirun)
            if check_cfg is not None and not args.multirun:
                check_cfg(cfg)
    except HydraException as err:  # composition, override parsing, a missing option
        raise ConfigError(composition_message(err)) from err


def composition_message(err: HydraException) -> str:
    """One line for Hydra's composition errors, the override or option first."""
    if isinstance(err, OverrideParseException):
        return f"{err.override}: {err.message.splitlines()[0]} (override syntax: {GRAMMAR_URL})"
    if isinstance(err, MissingConfigException) and err.missing_cfg_file and err.options:
        group, _, name = err.missing_cfg_file.rpartition("/")
        return f"{group}={name}: no such option; options: {', '.join(err.options)}"
    lines = str(err).split("Config search path:")[0].strip().splitlines()
    found = re.match(r"Could not override '([^']+)'\.$", lines[0])
    if found and isinstance(err.__cause__, ConfigAttributeError | ConfigKeyError):
        return "; ".join([f"{found[1]}: no such setting", *lines[1:]])
    found = re.match(r"Ambiguous value for argument '(.+)'$", lines[0])
    if found:
        return (
            f"{found[1]}: a value with commas; write key=[a,b] for a list, quote it for a"
            " string (key='a,b'), or add -m to sweep over it"
        )
    return one_line("\n".join(lines))


def script_main(config_name: str, job: Job, *, config_path: Path | None = None,
                argv: list[str] | None = None,
                check_argv: Callable[[list[str]], None] | None = None,
                check_cfg: Callable[[DictConfig], None] | None = None) -> None:  # fmt: skip
    """Run ``job(cfg)`` as the Hydra main of ``<config_path>/<config_name>.yaml`` (default: the
    configs folder, :func:`dlc.config_path.config_dir`) with the overrides ``argv`` (default:
    ``sys.argv[1:]``), ``-m`` sweeps and launchers included. The command line is checked first
    (:func:`check_command_line`, after ``check_argv(argv)`` when given: a script's own
    rule, raising :class:`DlcError`; and ``check_cfg(cfg)`` on the composed config of a
    single run, before Hydra writes into its folder); user-caused errors end as one
    ``error:`` line with exit status 2, ``DLC_DEBUG=1`` gives tracebacks. The Hydra job is
    named after the script.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if debug():
        os.environ["HYDRA_FULL_ERROR"] = "1"
    with reported():
        if check_argv is not None:
            check_argv(argv)
        path = str(config_path or config_dir())
        check_command_line(path, config_name, argv, check_cfg)

    def task(cfg: DictConfig) -> None:
        with reported():
            job(cfg)

    sys.argv = [sys.argv[0], *argv, f"hydra.job.name={Path(sys.argv[0]).stem}"]
    hydra.main(config_path=path, config_name=config_name, version_base="1.3")(task)()
