"""Random and mutated configs and flags: a Config or one ConfigError line naming the field; exit 0/2/3.

In-process (cheap, ~200 examples): ``config_from_dict`` on mutations of the full default tree (keys
deleted, unknown keys added, values replaced by wrong types, negative, zero, NaN, inf, huge,
strings, lists, bounds swapped) either returns a Config that round-trips or raises ConfigError with
one line that starts with a dotted field path and says what is allowed. Never another exception.

Through the real CLI (a few examples per subcommand, ~1 s each): an invalid config exits 2 with the
same one line before doing any work (the out folder stays empty); a valid one reaches a cheap,
expected refusal. Bad flag values exit 2 with one line naming the flag; nothing partial is written.

Numbers include the extremes (integers of hundreds of digits, +-1.7e308, subnormals) and unknown keys
any text. Strings handed to the CLI avoid ``[``, ``]`` and ``:`` (rich markup and emoji codes):
those have their own tests in test_markup_in_user_text.py.
"""

from __future__ import annotations

import ast
import copy
import math
import re
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, Phase, assume, given, seed, settings
from hypothesis import strategies as st
from robustness_checks import assert_no_partial_files, assert_one_line_error, assert_usage_error

from deadbeat_cli.config import Config, config_from_dict, config_to_dict, load_config
from deadbeat_cli.errors import ConfigError
from deadbeat_cli.stages import SCENARIOS
from tests.conftest import run_cli

BASE = config_to_dict(Config())
SUBCOMMANDS = ("gait", "sample", "fit", "control", "scenario", "run")

#: "<path>: <what is wrong / what is allowed>", the path dotted with [i] indices (or "config")
_KEY = r"""(?:[\w-]+|'(?:[^'\\]|\\.)*'|"(?:[^"\\]|\\.)*")"""  # a name, or a repr()'d key
MESSAGE = re.compile(rf"^(?P<path>(?P<head>{_KEY})(?:\.{_KEY}|\[\d+\])*): \S.*$")
SAYS_ALLOWED = re.compile(r"allowed|expected|choose one of|must|not found|not valid YAML")

FUZZ = settings(max_examples=200, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
CLI_FUZZ = settings(max_examples=2, deadline=None, database=None,  # no shrinking: ~1 s per example
                    phases=[Phase.explicit, Phase.generate],
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                           HealthCheck.filter_too_much])


# ------------------------------------------------------------------------------------ strategies
def _nodes(d: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path into the tree (dict keys and list indices), parents before children."""
    out = [prefix]
    if isinstance(d, dict):
        for k, v in d.items():
            out += _nodes(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out += _nodes(v, prefix + (i,))
    return out


def _lookup(d: Any, path: tuple) -> Any:
    for k in path:
        d = d[k]
    return d


PATHS = [p for p in _nodes(BASE) if p]
DICT_PATHS = [p for p in _nodes(BASE) if isinstance(_lookup(BASE, p), dict)]
PAIR_PATHS = [p for p in PATHS if isinstance(_lookup(BASE, p), list) and len(_lookup(BASE, p)) >= 2]

safe_text = st.text(alphabet="abcdefghijklmnopqrstuvwxyz0123456789 _-.", max_size=12)
identifiers = st.from_regex(r"[a-z][a-z0-9_]{0,10}", fullmatch=True)
finite_numbers = st.one_of(
    st.integers(-(2**63), 2**63),
    st.floats(min_value=-1e15, max_value=1e15, allow_nan=False),
    st.sampled_from([0, 0.0, -0.0, -1, 1e-300, -1e-300, 1e15, -1e15, 2**31, 2**32, 1e-12]),
    st.sampled_from([10**400, -(10**400), 2**64, 1.7e308, -1.7e308, 5e-324, -5e-324]),
)
bad_values = st.one_of(
    finite_numbers,
    st.sampled_from([math.nan, math.inf, -math.inf, True, False, None, "", "fast", "1.0", [], {}]),
    safe_text,
    st.lists(st.one_of(finite_numbers, safe_text, st.none()), max_size=4),
    st.dictionaries(identifiers, finite_numbers, max_size=2),
)


@st.composite
def mutation(draw, d: dict) -> tuple[str, tuple]:
    """Apply one mutation to ``d`` in place; return (kind, path it touched)."""
    kind = draw(st.sampled_from(["replace", "delete", "unknown_key", "replace", "replace", "swap",
                                 "scale", "resize"]))
    if kind == "unknown_key":
        path = draw(st.sampled_from(DICT_PATHS))
        try:
            node = _lookup(d, path)
        except (KeyError, IndexError, TypeError):
            return "noop", ()
        if not isinstance(node, dict):
            return "noop", ()
        key = draw(st.one_of(identifiers, st.integers(0, 99), st.text(max_size=6)))
        if key in node:
            return "noop", ()
        node[key] = draw(bad_values)
        return kind, path + (key,)
    path = draw(st.sampled_from(PATHS))
    try:
        parent = _lookup(d, path[:-1])
        current = parent[path[-1]]
    except (KeyError, IndexError, TypeError):
        return "noop", ()
    if kind == "delete":
        if isinstance(parent, dict):
            del parent[path[-1]]
        elif isinstance(parent, list):
            parent.pop(path[-1])
        return kind, path
    if kind == "swap":
        if isinstance(current, list) and len(current) >= 2:
            current[0], current[1] = current[1], current[0]
            return kind, path
        return "noop", ()
    if kind == "scale":  # plausible but possibly out of range: negative, zero, huge, tiny
        if isinstance(current, (int, float)) and not isinstance(current, bool):
            factor = draw(st.sampled_from([-1, 0, 10, 1e6, 1e-6, 0.5, 2]))
            parent[path[-1]] = type(current)(current * factor) if isinstance(current, float) else \
                int(current * factor)
            return kind, path
        return "noop", ()
    if kind == "resize":
        if isinstance(current, list):
            if draw(st.booleans()) and current:
                current.pop()
            else:
                current.append(draw(finite_numbers))
            return kind, path
        return "noop", ()
    parent[path[-1]] = draw(bad_values)
    return kind, path


@st.composite
def mutated_config(draw) -> tuple[Any, list[tuple]]:
    d = copy.deepcopy(BASE)
    if draw(st.integers(0, 19)) == 19:  # now and then the whole document is the wrong thing
        return draw(st.sampled_from([None, [], "model", 3, [BASE]])), [("config",)]
    touched = []
    for _ in range(draw(st.integers(1, 4))):
        kind, path = draw(mutation(d))
        if kind != "noop":
            touched.append(path)
    if draw(st.booleans()):  # partial configs are completed from defaults
        for section in draw(st.lists(st.sampled_from(list(BASE)), max_size=3, unique=True)):
            if isinstance(d, dict) and section in d and not any(p and p[0] == section for p in touched):
                del d[section]
    return d, touched


def _check_outcome(data: Any, touched: list[tuple]) -> Config | str:
    """The property: a round-tripping Config, or one ConfigError line naming a touched section."""
    try:
        cfg = config_from_dict(data)
    except ConfigError as exc:
        msg = str(exc)
        assert "\n" not in msg and "\r" not in msg, msg
        m = MESSAGE.match(msg)
        assert m, f"message does not start with a field path: {msg!r}"
        head = m.group("head")
        if head[0] in "'\"":
            head = ast.literal_eval(head)
        sections = {str(p[0]) for p in touched if p}
        assert head == "config" or head in sections, (msg, touched)
        assert SAYS_ALLOWED.search(msg), f"message does not say what is allowed: {msg!r}"
        return msg
    assert isinstance(cfg, Config)
    again = config_from_dict(config_to_dict(cfg))
    assert again == cfg
    for path in _nodes(config_to_dict(cfg)):
        v = _lookup(config_to_dict(cfg), path)
        if isinstance(v, float):
            assert math.isfinite(v), path
    return cfg


def _check_load_outcome(p: Path) -> Config | str:
    """``load_config(p)``: a Config, or one ConfigError line, ``<file>: not valid YAML...`` or a field path.

    Both outcomes are checked (a rejected file is not a free pass): the message is one line, starts
    with the file (unreadable YAML) or with a dotted field path (``config`` for the whole document),
    and says what is allowed.
    """
    try:
        cfg = load_config(p)
    except ConfigError as exc:
        msg = str(exc)
        assert "\n" not in msg and "\r" not in msg, msg
        if msg.startswith(f"{p}: "):
            assert msg.startswith(f"{p}: not valid YAML"), msg
        else:
            assert MESSAGE.match(msg), f"message does not start with a field path: {msg!r}"
        assert SAYS_ALLOWED.search(msg), f"message does not say what is allowed: {msg!r}"
        return msg
    assert isinstance(cfg, Config)
    return cfg


# ------------------------------------------------------------------------------------ in-process
@FUZZ
@given(mutated_config())
def test_config_from_dict_returns_config_or_one_line_config_error(case) -> None:
    data, touched = case
    _check_outcome(data, touched)


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(st.text(alphabet=st.characters(blacklist_categories=["Cs"], blacklist_characters="[]"),
               max_size=80))
def test_load_config_on_random_text(tmp_path_factory, text: str) -> None:
    p = tmp_path_factory.mktemp("yaml") / "c.yaml"
    p.write_text(text, encoding="utf-8", errors="surrogatepass")
    _check_load_outcome(p)


@settings(max_examples=40, deadline=None, derandomize=True, database=None)
@given(st.binary(max_size=64))
def test_load_config_on_random_bytes(tmp_path_factory, raw: bytes) -> None:
    p = tmp_path_factory.mktemp("yaml") / "c.yaml"
    p.write_bytes(raw)
    _check_load_outcome(p)


@pytest.mark.parametrize("mutate, field", [
    (lambda d: d["sample"].__setitem__("chunk_size", 0), "sample.chunk_size"),
    (lambda d: d["sample"].__setitem__("n", 0), "sample.n"),
    (lambda d: d["simulation"].__setitem__("max_step", 0.01), "simulation.max_step"),
    (lambda d: d["simulation"].__setitem__("rtol", math.nan), "simulation.rtol"),
    (lambda d: d["gait"].__setitem__("push_off_bracket", [1.0, 0.0]), "gait.push_off_bracket"),
    (lambda d: d["fit"].__setitem__("test_fraction", 1.0), "fit.test_fraction"),
    (lambda d: d["controller"].__setitem__("max_iterations", 0), "controller.max_iterations"),
    (lambda d: d["scenarios"].__setitem__("perturbation_speeds", [-0.9, 0.3]),
     "scenarios.perturbation_speeds[1]"),
    (lambda d: d["scenarios"].__setitem__("stone_foot_placement", [0.6, 0.4]),
     "scenarios.stone_foot_placement"),
    (lambda d: d["nominal"].__setitem__("foot_placement", math.inf), "nominal.foot_placement"),
    (lambda d: d["control"]["phase_a"].__setitem__("duration", -0.2), "control.phase_a.duration"),
    (lambda d: d["control"].__setitem__("kd", "auto"), "control.kd"),
    (lambda d: d["sample"].__setitem__("grid_step", [0.1, 0.05]), "sample.grid_step"),
    (lambda d: d["model"].__setitem__("calf", 5), "model.calf"),
])
def test_every_section_names_its_field(mutate, field) -> None:
    d = copy.deepcopy(BASE)
    mutate(d)
    with pytest.raises(ConfigError) as exc:
        config_from_dict(d)
    msg = str(exc.value)
    assert msg.startswith(field + ":") and "\n" not in msg, msg


# ------------------------------------------------------------------------------------ CLI
def _cheap_args(sub: str, out: Path, valid_config: bool) -> tuple[list[str], str]:
    """Arguments that reach a cheap, expected refusal once the config is loaded, and its text."""
    if sub == "gait":  # --speed is checked before the config is read: only with a valid config
        return ["gait", "--no-plots"] + (["--speed", "0.5"] if valid_config else []), "--speed"
    if sub == "sample":
        return ["sample", "--points", str(out / "missing.csv"), "--no-plots"], "file not found"
    if sub == "fit":
        return ["fit", "--no-plots"], "samples file not found"
    if sub == "control":
        return ["control", "--speed", "-1.0", "--ref", "-1.1"], "model file not found"
    if sub == "scenario":
        return ["scenario", "walking-on-the-moon", "--no-plots"], "is not one of"
    return ["run"], ""  # only reached with an invalid config


def _cli_mutated_config(tmp_path_factory, sub: str, case, as_json: bool) -> None:
    data, touched = case
    try:
        config_from_dict(data)
        valid = True
    except ConfigError as exc:
        valid, expected = False, str(exc)
    assume(not valid or sub != "run")  # a valid config would run the whole pipeline
    tmp = tmp_path_factory.mktemp("cli")
    cfg_file, out = tmp / "c.yaml", tmp / "out"
    cfg_file.write_text(yaml.safe_dump(data, sort_keys=False))
    args, text = _cheap_args(sub, out, valid)
    r = run_cli(*args, "--config", str(cfg_file), "--out", str(out), *(["--json"] if as_json else []),
                timeout=120)
    if valid:
        assert_one_line_error(r, 2, text)
    else:
        line = assert_one_line_error(r, 2)
        assert line == f"error: {expected}", (line, expected)
        assert not out.exists() or not any(out.iterdir()), "work was done despite an invalid config"
    assert r.stdout == ""
    assert_no_partial_files(out)


def _make_cli_config_test(sub: str, salt: int):
    # one test per subcommand, each with its own seed (derandomize would give all the same examples)
    @seed(4100 + salt)
    @settings(CLI_FUZZ, max_examples=3)
    @given(case=mutated_config(), as_json=st.booleans())
    def test(tmp_path_factory, case, as_json) -> None:
        _cli_mutated_config(tmp_path_factory, sub, case, as_json)

    test.__name__ = f"test_cli_mutated_config_{sub}"
    test.__doc__ = f"`deadbeat {sub}` on a mutated config: one line and exit 2, or a cheap refusal."
    return test


for _i, _sub in enumerate(SUBCOMMANDS):
    globals()[f"test_cli_mutated_config_{_sub}"] = _make_cli_config_test(_sub, _i)


SPEEDS = st.one_of(st.sampled_from(["nan", "inf", "-inf", "0", "0.5", "-0", "-5.0001", "-1e308",
                                    "1e308", "-1e-320"]),
                   st.floats(allow_nan=True, allow_infinity=True).map(repr))
FLAG_CASES = {
    "gait": st.one_of(
        st.tuples(st.just("--speed"), SPEEDS.filter(lambda s: not (-5 <= float(s) < 0))),
        st.tuples(st.just("--tracking"), safe_text.filter(lambda s: s not in ("ideal",
                                                                              "computed-torque")))),
    "sample": st.one_of(
        st.tuples(st.just("--jobs"), st.integers(-5, 0).map(str)),
        st.tuples(st.just("--n"), st.sampled_from(["0", "-3", "10000001"])),
        st.tuples(st.just("--seed"), st.sampled_from(["-1", "-99"])),
        st.tuples(st.just("--design"), safe_text.filter(lambda s: s not in ("grid", "random", "lhs",
                                                                            "sobol", "points"))),
        st.tuples(st.just("--backend"), safe_text.filter(lambda s: s not in ("loky", "dask")))),
    "fit": st.one_of(
        st.tuples(st.just("--kernel"), safe_text.filter(lambda s: s not in ("rbf", "matern52"))),
        st.tuples(st.just("--seed"), st.sampled_from(["-1", "-7", "0", "12"]))),
    "control": st.one_of(
        st.tuples(st.just("--speed"), SPEEDS),
        st.tuples(st.just("--ref"), SPEEDS),
        st.tuples(st.just("--foot-placement"), st.sampled_from(["nan", "-1", "0.4", "9"]))),
    "scenario": st.one_of(
        st.tuples(st.just("NAME"), safe_text.filter(lambda s: s.strip() and not s.startswith("-")
                                                    and s not in SCENARIOS)),
        st.tuples(st.just("--refinement"), safe_text.filter(lambda s: s not in ("fixed-gain", "secant",
                                                                                "none"))),
        st.tuples(st.just("--controller"), safe_text.filter(lambda s: s not in ("fit", "exact")))),
    "run": st.tuples(st.just("--jobs"), st.integers(-3, 0).map(str)),
}


#: flags that override a config field may name the field instead of the flag (or, for checks that
#: need the model's box, stop earlier at the missing model file)
OVERRIDES = {("gait", "--tracking"): ("control.tracking",), ("sample", "--design"): ("sample.design",),
             ("sample", "--n"): ("sample.n",), ("sample", "--seed"): ("sample.seed",),
             ("fit", "--kernel"): ("fit.kernel",), ("fit", "--seed"): ("fit.seed",),
             ("scenario", "NAME"): ("scenario",), ("scenario", "--refinement"): ("controller.refinement",),
             ("scenario", "--controller"): ("controller.kind",)}


def _cli_flag_values(tmp_path_factory, sub: str, flag: str, value: str) -> None:
    tmp = tmp_path_factory.mktemp("flags")
    out = tmp / "out"
    if sub == "scenario":
        name = value if flag == "NAME" else "perturbation"
        args = ["scenario", name, "--no-plots"] + ([] if flag == "NAME" else [flag, value])
    elif sub == "control":
        base = {"--speed": "-1.0", "--ref": "-1.1"}
        base[flag] = value
        args = ["control", *[x for kv in base.items() for x in kv]]
    elif sub == "sample":  # a valid value would sample: point at a missing points file instead
        args = ["sample", flag, value, "--no-plots"]
        if flag not in ("--design",):
            args += ["--points", str(tmp / "missing.csv")]
    elif sub == "fit":
        args = ["fit", flag, value, "--no-plots"]
    else:
        args = [sub, flag, value] + (["--no-plots"] if sub == "gait" else [])
    r = run_cli(*args, "--out", str(out), timeout=120)
    assert "Traceback" not in r.stderr, r.stderr[-3000:]
    assert r.returncode in (0, 2, 3), (r.returncode, r.stderr[-2000:])
    assert r.returncode == 2, "every case here is a refusal (bad value, or a missing input file)"
    if any(ln.lstrip().startswith("Usage:") for ln in r.stderr.splitlines()):
        assert_usage_error(r, flag)  # typer's own parse/range error (see test_run_jobs_zero_...)
    else:
        line = assert_one_line_error(r, 2)
        names = (flag, *OVERRIDES.get((sub, flag), ()), "file not found")
        assert any(n in line for n in names), (names, line)
    assert_no_partial_files(out)


def _make_cli_flag_test(sub: str, salt: int):
    @seed(4200 + salt)
    @CLI_FUZZ
    @given(case=FLAG_CASES[sub])
    def test(tmp_path_factory, case) -> None:
        _cli_flag_values(tmp_path_factory, sub, *case)

    test.__name__ = f"test_cli_flag_values_{sub}"
    test.__doc__ = (f"Odd flag values to `deadbeat {sub}` with the paper's config: exit 0/2/3, one "
                    "line, never a traceback or a partial file.")
    return test


for _i, _sub in enumerate(SUBCOMMANDS):
    globals()[f"test_cli_flag_values_{_sub}"] = _make_cli_flag_test(_sub, _i)


# ------------------------------------------------------------------------------------ known bugs
@pytest.mark.parametrize("field, value", [(("sample", "n"), 10**400), (("model", "g"), 10**400),
                                          (("control", "kd"), -(10**400))],
                         ids=["sample.n", "model.g", "control.kd"])
def test_huge_integer_is_a_config_error(field, value) -> None:
    d = copy.deepcopy(BASE)
    d[field[0]][field[1]] = value
    with pytest.raises(ConfigError, match=re.escape(".".join(field))):
        config_from_dict(d)


@pytest.mark.parametrize("sample", [
    {"grid_step": [5e-324, 0.05, 0.1]},
    {"foot_placement": [-1.7e308, 1.7e308]},
    {"push_off": [0.0, 1e308], "grid_step": [0.1, 0.05, 1e-10]},
])
def test_overflowing_grid_is_a_config_error(sample) -> None:
    with pytest.raises(ConfigError, match=r"sample\."):
        config_from_dict({"sample": sample})


@settings(max_examples=100, deadline=None, derandomize=True, database=None)
@given(path=st.sampled_from([p for p in PATHS if isinstance(_lookup(BASE, p), (int, float))]),
       value=st.sampled_from([10**400, -(10**400), 1.7e308, -1.7e308, 5e-324]))
def test_extreme_numbers_give_config_error(path, value) -> None:
    d = copy.deepcopy(BASE)
    _lookup(d, path[:-1])[path[-1]] = value
    _check_outcome(d, [path])


def test_unknown_key_with_newline_is_one_line() -> None:
    with pytest.raises(ConfigError) as exc:
        config_from_dict({"model": {"mass\nx": 1}})
    assert "\n" not in str(exc.value)


def test_deeply_nested_yaml_is_a_config_error(tmp_path) -> None:
    p = tmp_path / "deep.yaml"
    p.write_text("model: " + "[" * 5000 + "\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(p)


def test_markup_in_a_config_key_is_printed_verbatim(tmp_path) -> None:
    cfg = tmp_path / "c.yaml"
    cfg.write_text('"[/x]": 1\n')
    r = run_cli("control", "--speed", "-1", "--ref", "-1", "--config", str(cfg), "--out",
                str(tmp_path / "out"), timeout=120)
    assert_one_line_error(r, 2, "[/x]", "unknown key")


def test_markup_in_a_scenario_name_is_printed_verbatim(tmp_path) -> None:
    r = run_cli("scenario", "[bold]walk", "--out", str(tmp_path / "out"), timeout=120)
    assert_one_line_error(r, 2, "[bold]walk")


def test_run_jobs_zero_is_one_line(tmp_path) -> None:
    r = run_cli("run", "--jobs", "0", "--out", str(tmp_path / "out"), timeout=120)
    assert_one_line_error(r, 2, "--jobs")
