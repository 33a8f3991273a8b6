"""`deadbeat config schema` and `deadbeat config show`: the schema checks what the loader checks field
by field (types, ranges, enums, unknown keys) on the shipped configs and the README's example, and
`show` prints a config the loader reads back with its auto fields derived."""

from __future__ import annotations

import copy
import dataclasses
import functools
import json
import math
import re
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from deadbeat_cli.config import AUTO, AUTO_FIELDS, Config, config_from_dict, config_to_dict, load_config
from deadbeat_cli.config.schema import config_schema
from deadbeat_cli.errors import ConfigError
from deadbeat_cli.robot import LATE_AUTO, resolve
from tests.conftest import PAPER_YAML, ROOT, run_cli

jsonschema = pytest.importorskip("jsonschema")

RABBIT_YAML = ROOT / "configs" / "robots" / "rabbit.yaml"
README_MARK = "# configs/robots/rabbit.yaml: RABBIT"
PAPER = config_to_dict(Config())


@pytest.fixture(scope="module")
def validator() -> Any:
    return jsonschema.Draft202012Validator(config_schema())


def _valid(validator: Any, data: Any) -> bool:
    return not list(validator.iter_errors(data))


def _loads(data: Any, base_dir: Path | None = None) -> bool:
    try:
        config_from_dict(data, base_dir)
    except ConfigError:
        return False
    return True


def _readme_rabbit() -> tuple[str, str]:
    """The README's RABBIT example (the YAML block holding its marker line), else the file it shows."""
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("**/*.md"))]:
        text = page.read_text() if page.is_file() else ""
        for block in re.findall(r"^```ya?ml\n(.*?)^```", text, flags=re.S | re.M):
            if README_MARK in block:
                return block, page.name
    return RABBIT_YAML.read_text(), RABBIT_YAML.name


def test_schema_is_a_draft_2020_12_schema():
    schema = config_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"

    def objects(node: Any) -> list[dict]:
        if isinstance(node, dict):
            here = [node] if node.get("type") == "object" or "properties" in node else []
            return here + [o for v in node.values() for o in objects(v)]
        return [o for v in node for o in objects(v)] if isinstance(node, list) else []

    assert all(o.get("additionalProperties") is False for o in objects(schema))
    for name, section in schema["$defs"].items():
        for key, prop in section["properties"].items():
            assert prop.get("description"), f"{name}.{key} has no description"


def test_cli_prints_the_schema():
    r = run_cli("config", "schema", timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) == config_schema()


def test_descriptions_come_from_the_field_comments():
    defs = config_schema()["$defs"]
    assert "6 ms swing-foot dip" in defs["SimulationConfig"]["properties"]["max_step"]["description"]
    assert defs["ControlConfig"]["properties"]["torque_limit"]["description"].startswith("|torque|")
    assert "total simulations" in defs["SampleConfig"]["properties"]["refit_every"]["description"]
    assert "online GP" in defs["ControllerConfig"]["properties"]["adapt_sigma"]["description"]


@pytest.mark.parametrize("path", sorted(ROOT.glob("configs/**/*.yaml")), ids=lambda p: p.name)
def test_every_shipped_config_is_valid(validator, path):
    data = yaml.safe_load(path.read_text())
    assert _valid(validator, data), [e.message for e in validator.iter_errors(data)]


def test_paper_and_rabbit_are_among_them():
    names = {p.relative_to(ROOT).as_posix() for p in ROOT.glob("configs/**/*.yaml")}
    assert {"configs/paper.yaml", "configs/robots/rabbit.yaml"} <= names


def test_hardware_grip_is_robust_mujoco_with_hardware_yamls_layer():
    """configs/hardware-grip.yaml asks what the layer costs on a floor with grip: every section but
    ``hardware`` is robust-mujoco.yaml's, and ``hardware`` is hardware.yaml's but for the observer's
    push band (``push_cutoff``, ``push_gate``), on there and off in hardware.yaml."""
    grip, mujoco, hardware = (load_config(ROOT / "configs" / f"{n}.yaml")
                              for n in ("hardware-grip", "robust-mujoco", "hardware"))
    band = {"push_cutoff": grip.hardware.push_cutoff, "push_gate": grip.hardware.push_gate}
    assert grip.hardware.push_cutoff > 0.0 == hardware.hardware.push_cutoff
    assert grip.hardware == dataclasses.replace(hardware.hardware, **band) != mujoco.hardware
    for field in Config.__dataclass_fields__:
        if field != "hardware":
            assert getattr(grip, field) == getattr(mujoco, field), field


def test_readme_rabbit_example_is_valid(validator):
    block, where = _readme_rabbit()
    data = yaml.safe_load(block)
    assert _valid(validator, data), (where, [e.message for e in validator.iter_errors(data)])
    assert "urdf" in data["model"]
    pytest.importorskip("pinocchio")
    assert _loads(data, RABBIT_YAML.parent)


def test_unknown_key_and_negative_mass_are_refused(validator):
    for mutate in (lambda d: d["model"].__setitem__("wings", 2),
                   lambda d: d.__setitem__("wings", 2),
                   lambda d: d["model"]["thigh"].__setitem__("mass", -7.0)):
        d = copy.deepcopy(PAPER)
        mutate(d)
        assert not _valid(validator, d) and not _loads(d)


# ------------------------------------------------------------------------- schema == loader, table
def _with(path: str, value: Any, base: dict | None = None) -> dict:
    d = copy.deepcopy(PAPER if base is None else base)
    node = d
    *parents, last = path.split(".")
    for k in parents:
        node = node.setdefault(k, {})
    node[last] = value
    return d


URDF_DIR = ROOT / "configs" / "robots"
ACCEPTED = [
    ("the paper", PAPER),
    ("empty file", None),
    ("empty mapping", {}),
    ("partial", {"model": {"thigh": {"mass": 8.0}}, "fit": {"restarts": 1}}),
    ("auto push-off", _with("nominal.push_off", AUTO)),
    ("auto box", _with("sample.grid_step", AUTO, _with("sample.speed", AUTO))),
    ("int for a float", _with("control.kp", 100)),
    ("kd null", _with("control.kd", None)),
    ("torque limit", _with("control.torque_limit", 300.0, {"control": {"tracking": "computed-torque"},
                                                          "simulation": {"simulator": "reference"}})),
    ("plant null", _with("plant", None)),
    ("plant partial", _with("plant", {"torso": {"com": 0.6}, "g": 9.7})),
    ("two controllers", _with("robustness.controllers", ["nominal", "deadbeat"])),
    ("classifier off", _with("controller.valid_probability", [0])),
    ("speed box edges", _with("sample.speed", [-5.0, -0.1])),
    ("perturbation speeds", _with("scenarios.perturbation_speeds", [-5.0, -0.01, -1.0])),
    ("foot placement edge", _with("nominal.foot_placement", 1.57)),
    ("adaptive design", _with("sample.design", "adaptive")),
    ("largest seed", _with("sample.seed", 2**32 - 1)),
    ("urdf", {"model": {"urdf": "rabbit.urdf", "g": 9.81}}),
]
REFUSED = [
    ("negative mass", _with("model.thigh.mass", -7.0)),
    ("zero length", _with("model.calf.length", 0)),
    ("zero gravity", _with("model.g", 0.0)),
    ("kp string", _with("control.kp", "fast")),
    ("kp bool", _with("control.kp", True)),
    ("kp auto", _with("control.kp", AUTO)),
    ("kd negative", _with("control.kd", -1.0)),
    ("tracking enum", _with("control.tracking", "perfect")),
    ("design enum", _with("sample.design", "hexagonal")),
    ("controller enum", _with("robustness.controllers", ["walker"])),
    ("no controllers", _with("robustness.controllers", [])),
    ("unknown top key", _with("wings", 2)),
    ("unknown nested key", _with("control.phase_a.wings", 2)),
    ("unknown link key", _with("model.torso.colour", "red")),
    ("section not a mapping", _with("fit", 3)),
    ("speed box positive", _with("sample.speed", [-1.0, 0.5])),
    ("speed box too fast", _with("sample.speed", [-6.0, -1.0])),
    ("push-off box", _with("sample.push_off", [0.0, 11.0])),
    ("foot placement box", _with("sample.foot_placement", [0.0, 0.6])),
    ("pair of three", _with("sample.foot_placement", [0.2, 0.4, 0.6])),
    ("grid step zero", _with("sample.grid_step", [0.0, 0.05, 0.1])),
    ("perturbation forward", _with("scenarios.perturbation_speeds", [-0.9, 0.2])),
    ("markov box", _with("robustness.markov_speed", [-2.4, 0.3])),
    ("probability one", _with("controller.valid_probability", [1.0])),
    ("sample n zero", _with("sample.n", 0)),
    ("sample n float", _with("sample.n", 10.5)),
    ("seed too large", _with("sample.seed", 2**32)),
    ("test fraction one", _with("fit.test_fraction", 1.0)),
    ("max step", _with("simulation.max_step", 0.004)),
    ("foot placement", _with("nominal.foot_placement", math.pi / 2)),
    ("mid-stance forward", _with("nominal.mid_stance_speed", 0.0)),
    ("adapt not bool", _with("controller.adapt", "yes")),
    ("plant urdf", _with("plant", {"urdf": "rabbit.urdf"})),
    ("plant unknown key", _with("plant", {"wings": 2})),
    ("plant negative mass", _with("plant", {"torso": {"mass": -1.0}})),
    ("plant link not a mapping", _with("plant", {"torso": 3})),
    ("urdf beside links", {"model": {"urdf": "rabbit.urdf", "torso": {"mass": 3.0}}}),
    ("urdf blank", {"model": {"urdf": "  "}}),
    ("urdf and negative g", {"model": {"urdf": "rabbit.urdf", "g": -9.81}}),
    ("not a mapping", [1, 2]),
]


@pytest.mark.parametrize("name, data", ACCEPTED, ids=[c[0] for c in ACCEPTED])
def test_schema_accepts_what_the_loader_accepts(validator, name, data):
    if name == "urdf":
        pytest.importorskip("pinocchio")
    assert _loads(data, URDF_DIR)
    assert _valid(validator, data), [e.message for e in validator.iter_errors(data)]


@pytest.mark.parametrize("name, data", REFUSED, ids=[c[0] for c in REFUSED])
def test_schema_refuses_what_the_loader_refuses(validator, name, data):
    if "urdf" in name:
        pytest.importorskip("pinocchio")
    assert not _loads(data, URDF_DIR)
    assert not _valid(validator, data)


# ---------------------------------------------------------------------- schema == loader, property
def _leaves(d: dict, prefix: str = "") -> list[str]:
    out = []
    for k, v in d.items():
        path = f"{prefix}{k}"
        out += _leaves(v, path + ".") if isinstance(v, dict) else [path]
    return out


def _value_at(path: str) -> Any:
    node: Any = PAPER
    for k in path.split("."):
        node = node[k]
    return node


#: leaves whose validity also depends on another field, which the loader alone checks: a COM within
#: its link, the simulator that a method, a torque limit or MuJoCo's tracking needs, MuJoCo's
#: durations in whole timesteps, any hardware setting other than ideal (MuJoCo only)
CROSS_FIELD = re.compile(r"^model\.\w+\.(com|length)$|^simulation\.(method|simulator)$"
                         r"|^control\.torque_limit$|^mujoco\.(timestep|control_rate|push_off_pulse|torque_off|impact_window)$"
                         r"|^hardware\.")
#: scalar leaves (lists are bounds the loader also wants ordered: the table covers them)
SCALAR_LEAVES = [p for p in _leaves(PAPER) if not CROSS_FIELD.match(p) and not isinstance(_value_at(p), list)]
#: the values the property draws besides random numbers and short strings; every leaf x every one of
#: them: bench/schema_agreement.py
FIXED_VALUES = [0, -0.0, 1, -1, 0.5, 1.5, math.pi / 2, -math.pi, math.pi, 3.2, 5, -5, -5.0001, 10, 60,
                1e-3, 1e-2, 1e-12, 0.003, 2**32 - 1, 2**32, None, True, False, AUTO, "", "ideal",
                "computed-torque", "reference", "DOP853", "sobol", "fit", "secant", "measured", "svm",
                "none", "margins", "rbf", "speed", [], [1.0], {}]
VALUES = st.one_of(
    st.sampled_from(FIXED_VALUES),
    st.floats(min_value=-1e6, max_value=1e6, allow_nan=False),
    st.integers(min_value=-10**6, max_value=10**6),
    st.text(max_size=5),
)


def comparable(path: str, value: Any) -> bool:
    """Not compared: a float with an integral value in an integer field (JSON Schema counts 2.0 an
    integer; the loader wants an int)."""
    schema_type = _field_schema(path).get("type")
    return not (schema_type == "integer" and isinstance(value, float) and value.is_integer())


# every leaf x every one of FIXED_VALUES, plus random values per leaf: bench/schema_agreement.py
@settings(max_examples=300, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(path=st.sampled_from(SCALAR_LEAVES), value=VALUES)
def test_schema_and_loader_agree_on_one_field(validator, path, value):
    """One leaf of the paper's config replaced: the schema accepts it exactly when the loader does."""
    assume(comparable(path, value))
    data = _with(path, value)
    assert _valid(validator, data) == _loads(data), (path, value)


@functools.cache
def _schema() -> dict:
    """config_schema() once (it reads the field comments from the source: ~65 ms a call); not mutated."""
    return config_schema()


def _field_schema(path: str) -> dict:
    schema = _schema()
    node = schema
    for k in path.split("."):
        node = node["properties"][k]
        while "$ref" in node or "anyOf" in node:
            node = (schema["$defs"][node["$ref"].rsplit("/", 1)[1]] if "$ref" in node
                    else node["anyOf"][0])
    return node


# ------------------------------------------------------------------------------------ config show
def _no_auto(d: Any, path: str = "") -> list[str]:
    if isinstance(d, dict):
        return [p for k, v in d.items() for p in _no_auto(v, f"{path}.{k}" if path else k)]
    return [path] if d == AUTO else []


def test_show_paper_reads_back_equal_with_nothing_auto(tmp_path, validator):
    r = run_cli("config", "show", "--config", str(PAPER_YAML), timeout=300)
    assert r.returncode == 0, r.stderr
    data = yaml.safe_load(r.stdout)
    assert _no_auto(data) == [] and _valid(validator, data)
    (tmp_path / "shown.yaml").write_text(r.stdout)
    # the paper's config has nothing robot-dependent left to resolve but the riser, which only a
    # step onto a foothold of another height sees (half the flat step at the nominal foot placement)
    paper = load_config(PAPER_YAML)
    assert paper.simulation.riser == AUTO
    assert load_config(tmp_path / "shown.yaml") == resolve(paper)
    leg = paper.model.thigh.length + paper.model.calf.length
    assert resolve(paper).simulation.riser == pytest.approx(leg * math.sin(0.375))


def test_show_json_is_the_same_config():
    r = run_cli("config", "show", "--json", timeout=300)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) == config_to_dict(resolve(load_config(PAPER_YAML)))


def test_show_rabbit_derives_every_auto_field(tmp_path, validator):
    pytest.importorskip("pinocchio")
    assert _no_auto(config_to_dict(load_config(RABBIT_YAML)))  # the file leaves them auto
    r = run_cli("config", "show", "--config", str(RABBIT_YAML), "--out", str(tmp_path), timeout=600)
    assert r.returncode == 0, r.stderr
    data = yaml.safe_load(r.stdout)
    assert _valid(validator, data)
    # the stepping stones are chosen inside the fitted valid region, so they wait for the fit
    assert _no_auto(data) == list(LATE_AUTO) and set(LATE_AUTO) < set(AUTO_FIELDS)
    assert all(f in r.stderr for f in LATE_AUTO)
    (tmp_path / "shown.yaml").write_text(r.stdout)
    assert config_to_dict(load_config(tmp_path / "shown.yaml")) == data


def test_show_bad_config_is_one_line_exit_2(tmp_path):
    r = run_cli("config", "show", "--config", str(tmp_path / "nope.yaml"), timeout=120)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and "not found" in r.stderr
