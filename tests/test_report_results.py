import copy
import json

import pytest
from hypothesis import given
from hypothesis import strategies as st
from test_report_helpers import results

from dabi_exp.formats.results import (
    STAGES,
    load_results,
    make_cumulative,
    validate_results,
    write_results,
)


def good():
    return results("dabi", 3, {"foam_ball": [5, 0, 2], "glue_jar": [1]})


def test_good_results_validate_and_extra_fields_are_kept():
    data = good()
    data["objects"][0]["trials"][0]["reason"] = "ok"
    data["git"] = "abc"
    assert validate_results(data, "x.json") is data


def _bad(mutate):
    data = good()
    mutate(data)
    return data


BAD_CASES = [
    ("not a mapping", lambda d: None, "top level"),
    ("missing method", lambda d: d.pop("method"), "missing key 'method'"),
    ("method not str", lambda d: d.update(method=3), "'method' must be"),
    ("seed str", lambda d: d.update(seed="0"), "'seed' must be an integer"),
    ("seed bool", lambda d: d.update(seed=True), "'seed' must be an integer"),
    ("objects not list", lambda d: d.update(objects={}), "'objects' must be a list"),
    ("object entry not mapping", lambda d: d["objects"].append(3), "'objects[2]'"),
    ("missing object", lambda d: d["objects"][0].pop("object"), "missing key 'objects[0].object'"),
    ("unknown object", lambda d: d["objects"][1].update(object="teapot"), "unknown object 'teapot'"),
    ("duplicate object", lambda d: d["objects"][1].update(object="foam_ball"), "more than once"),
    ("trained not bool", lambda d: d["objects"][0].update(trained="yes"), "objects[0].trained"),
    ("missing trials", lambda d: d["objects"][0].pop("trials"), "objects[0].trials"),
    ("empty trials", lambda d: d["objects"][0].update(trials=[]), "is empty"),
    ("trial seed missing", lambda d: d["objects"][0]["trials"][1].pop("seed"),
     "objects[0].trials[1].seed"),
    ("stages missing", lambda d: d["objects"][0]["trials"][0].pop("stages"),
     "objects[0].trials[0].stages"),
    ("stage missing", lambda d: d["objects"][0]["trials"][0]["stages"].pop("close"),
     "missing key 'objects[0].trials[0].stages.close'"),
    ("stage not bool", lambda d: d["objects"][0]["trials"][0]["stages"].update(open=1),
     "stages.open' must be true/false"),
    ("unknown stage", lambda d: d["objects"][0]["trials"][0]["stages"].update(lift=True),
     "unknown stage"),
    ("not cumulative", lambda d: d["objects"][0]["trials"][1]["stages"].update(pick=True),
     "not cumulative: 'pick' is true but earlier stage 'open' is false"),
]


@pytest.mark.parametrize("name,mutate,message", BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_bad_results_name_file_and_field(name, mutate, message):
    data = None if name == "not a mapping" else _bad(mutate)
    with pytest.raises(ValueError) as e:
        validate_results(data if data is not None else [1], "runs/a/eval/results.json")
    assert str(e.value).startswith("runs/a/eval/results.json: ")
    assert message in str(e.value)


def test_make_cumulative_examples():
    assert make_cumulative({"open": True, "pick": False, "move": True, "place": True, "close": True}) == {
        "open": True, "pick": False, "move": False, "place": False, "close": False}
    assert make_cumulative({"open": True, "pick": True}) == {
        "open": True, "pick": True, "move": False, "place": False, "close": False}
    assert all(make_cumulative({s: True for s in STAGES}).values())
    with pytest.raises(ValueError, match="unknown stage"):
        make_cumulative({"lift": True})


@given(st.fixed_dictionaries({s: st.booleans() for s in STAGES}))
def test_make_cumulative_is_a_valid_prefix(flags):
    out = make_cumulative(flags)
    assert list(out) == list(STAGES)
    values = list(out.values())
    assert values == sorted(values, reverse=True)  # True...True False...False
    assert all(flags[s] for s in STAGES if out[s])  # never invents a stage
    assert make_cumulative(out) == out
    data = {"method": "m", "seed": 0,
            "objects": [{"object": "eye_cream", "trained": False, "trials": [{"seed": 0, "stages": out}]}]}
    validate_results(data, "h")


def test_write_and_load_roundtrip_atomic(tmp_path):
    path = tmp_path / "run" / "eval" / "results.json"
    write_results(good(), path)
    assert load_results(path) == good()
    assert [p.name for p in path.parent.iterdir()] == ["results.json"]  # no tmp file left


def test_write_refuses_invalid_and_leaves_old_file(tmp_path):
    path = tmp_path / "results.json"
    write_results(good(), path)
    bad = copy.deepcopy(good())
    bad["objects"][0]["object"] = "teapot"
    with pytest.raises(ValueError, match="teapot"):
        write_results(bad, path)
    assert json.loads(path.read_text()) == good()
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"]


def test_load_names_the_file(tmp_path):
    path = tmp_path / "results.json"
    path.write_text("{not json")
    with pytest.raises(ValueError, match=f"{path}: not valid JSON"):
        load_results(path)
    path.write_text('{"method": "dabi", "seed": 0}')
    with pytest.raises(ValueError, match=f"{path}: missing key 'objects'"):
        load_results(path)
