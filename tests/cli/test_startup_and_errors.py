"""Issue #11 §2, §4 (exception handling), §5.2, §5.4: what start-up imports, how the CLI ends
on usage errors, bugs and OS errors, and that every exception class survives pickling.

Start-up *time* is measured in benchmarks/bench_startup.py, not asserted here.
"""

import inspect
import pickle
import subprocess
import sys

import pytest
from cli_assert import assert_bad_input
from click.testing import CliRunner

import gpcdrive
from gpcdrive import errors
from gpcdrive.cli import exits
from gpcdrive.cli.main import cli

HEAVY = ("numba", "control", "matplotlib", "scipy")


def test_import_loads_no_heavy_library():
    # a fresh interpreter: `import gpcdrive` and the CLI group import none of them
    code = ("import sys, gpcdrive, gpcdrive.cli.main\n"
            f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == ""


def test_design_and_config_show_load_no_heavy_library():
    # the two commands with start-up targets: no numba, python-control, matplotlib, scipy
    code = ("import sys, contextlib, io\n"
            "from gpcdrive.cli.main import cli\n"
            "for args in (['design'], ['config', 'show']):\n"
            "    with contextlib.redirect_stdout(io.StringIO()):\n"
            "        cli.main(args, standalone_mode=False)\n"
            f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == ""


def test_lazy_exports_resolve_to_the_defining_objects():
    from gpcdrive.control.rst import RSTController
    from gpcdrive.plant.two_mass import TwoMassParams

    assert gpcdrive.RSTController is RSTController
    assert gpcdrive.TwoMassParams is TwoMassParams
    for name in gpcdrive.__all__:
        assert getattr(gpcdrive, name) is not None
    assert set(gpcdrive.__all__) <= set(dir(gpcdrive))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        gpcdrive.nope  # noqa: B018


# ---- every exception class pickles (they cross process pools and Dask workers) -----------

def _example(cls):
    """An instance of ``cls`` built from its own signature (extra args get sample values)."""
    params = [p for p in inspect.signature(cls.__init__).parameters.values()
              if p.name != "self" and p.kind is p.POSITIONAL_OR_KEYWORD]
    if not params or params[0].name in ("args",):
        return cls("something went wrong")
    samples = {"field": "gpc.Nu", "value": 700, "allowed": "an integer in [1, 600]",
               "path": "--config 'x.toml'", "reason": "not UTF-8 text",
               "what": "sweep grid points", "cost": 2e6, "limit_key": "limits.max_sweep_points",
               "limit": 1e6}
    return cls(*[samples[p.name] for p in params])


EXCEPTIONS = [c for _, c in inspect.getmembers(errors, inspect.isclass)
              if issubclass(c, BaseException) and c.__module__ == errors.__name__]


def test_exception_list_is_complete():
    names = {c.__name__ for c in EXCEPTIONS}
    assert {"GpcdriveError", "ParameterError", "ConfigError", "InputFileError",
            "CostLimitError", "TimebaseError", "UnstableDesignWarning"} <= names


@pytest.mark.parametrize("cls", EXCEPTIONS, ids=lambda c: c.__name__)
def test_every_exception_round_trips_through_pickle(cls):
    e = _example(cls)
    back = pickle.loads(pickle.dumps(e))
    assert type(back) is cls and str(back) == str(e) and back.args == e.args
    assert {k: v for k, v in vars(back).items()} == {k: v for k, v in vars(e).items()}


def test_parameter_error_from_a_process_pool():
    # issue 5.2: a ParameterError raised in a worker arrives as itself, not BrokenProcessPool
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(1) as ex:
        fut = ex.submit(errors.ParameterError, "gpc.Nu", 700, "an integer in [1, 600]")
        e = fut.result(timeout=60)
    assert isinstance(e, errors.ParameterError) and e.field == "gpc.Nu"


# ---- usage errors: one `error:` line, exit 2 (issue 5.4) ----------------------------------

@pytest.mark.parametrize("args,needle", [
    (["design", "--foo"], "--foo"),
    (["nosuchcommand"], "nosuchcommand"),
    (["sweep", "--workers", "abc"], "--workers"),
    (["codegen"], "--out"),
    (["bench", "--np", "abc"], "--np"),
    (["bench", "--np", "0"], "--np"),
    (["bench", "--steps", "5"], "--steps"),
    (["config", "list", "--set", "x"], "--set"),
    (["simulate", "--set"], "--set"),
])
def test_usage_errors_are_one_line(args, needle):
    assert_bad_input(CliRunner().invoke(cli, args), needle)


def test_bench_huge_np_errors_before_any_progress_bar():
    r = CliRunner().invoke(cli, ["bench", "--np", "10000000"])
    assert_bad_input(r, "gpc.Np")
    assert "%|" not in r.stderr and "\r" not in r.stderr


def test_bare_command_prints_help():
    r = CliRunner().invoke(cli, [])
    assert r.exit_code == 0 and "Commands:" in r.stdout


# ---- a bug is exit 1 "internal error"; an OS error exit 1 naming the path ------------------

def test_bug_is_internal_error(monkeypatch):
    import gpcdrive.cli.design as design_cmd

    def broken(*a, **k):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(design_cmd, "design_summary", broken)
    r = CliRunner().invoke(cli, ["design"])
    assert r.exit_code == 1 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0] == ("internal error: ZeroDivisionError: float division by zero — "
                        + exits.REPORT_HINT)
    monkeypatch.setenv("GPCDRIVE_DEBUG", "1")
    r = CliRunner().invoke(cli, ["design"])
    assert r.exit_code == 1 and "Traceback" in r.stderr and "internal error:" in r.stderr


def test_os_error_names_the_path(tmp_path):
    out = tmp_path / "c"
    (out / "gpc.c").mkdir(parents=True)  # the destination of a file is a directory
    r = CliRunner().invoke(cli, ["codegen", "--out", str(out)])
    assert r.exit_code == 1 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and str(out / "gpc.c") in lines[0]
    assert sorted(p.name for p in out.iterdir()) == ["gpc.c"]  # gpc.h not written either
    assert not any((out / "gpc.c").iterdir())


def test_internal_error_line_has_no_newlines():
    assert exits.one_line("a\n  b\tc\n") == "a b c"


def test_debug_env_is_off_by_default(monkeypatch):
    monkeypatch.delenv("GPCDRIVE_DEBUG", raising=False)
    assert not exits.debug()
    monkeypatch.setenv("GPCDRIVE_DEBUG", "0")
    assert not exits.debug()
