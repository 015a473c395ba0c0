"""The studio's server: every endpoint through Starlette's test client, and every refusal."""

import base64
import copy
import difflib
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("starlette")

from starlette.testclient import TestClient  # noqa: E402
from typer.testing import CliRunner  # noqa: E402

from cli.main import app as cli  # noqa: E402
from fuzzyrled.io.yamlreader import read_yaml  # noqa: E402
from fuzzyrled.studio.server import MAX_BODY, TOKEN_COOKIE, create_app  # noqa: E402
from fuzzyrled.studio.session import open_session  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
# the planner ruleset before issue 13, frozen: the tests edit known lines and numbers
PAPER = ROOT / "tests" / "data" / "rled_avoidance_v1.yaml"
TOKEN = "s3cret-token"


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    shutil.copy(PAPER, tmp_path / "rled_avoidance.yaml")
    return tmp_path


@pytest.fixture
def client(folder: Path) -> TestClient:
    session = open_session(str(folder / "rled_avoidance.yaml"), folder)
    return TestClient(create_app(session, TOKEN), headers={"X-Studio-Token": TOKEN})


def bare(folder: Path) -> TestClient:
    session = open_session(str(folder / "rled_avoidance.yaml"), folder)
    return TestClient(create_app(session, TOKEN))


def data(client: TestClient) -> dict:
    return client.get("/api/session").json()["data"]


def floats(text: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(text), dtype="<f4")


# -- the guard ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("method", "path"),
    [
        ("GET", "/"),
        ("GET", "/api/session"),
        ("GET", "/static/main.js"),
        ("POST", "/api/validate"),
        ("POST", "/api/evaluate"),
        ("POST", "/api/diff"),
        ("POST", "/api/save"),
        ("POST", "/api/replay"),
        ("POST", "/api/sweep"),
    ],
)
def test_every_request_without_the_token_is_refused(folder, method, path):
    client = bare(folder)
    assert client.request(method, path, json={}).status_code == 401
    wrong = client.request(method, path, json={}, headers={"X-Studio-Token": "guess"})
    assert wrong.status_code == 403
    assert (folder / "rled_avoidance.yaml").read_bytes() == PAPER.read_bytes()


def test_the_token_may_come_in_the_query_a_header_or_the_cookie_the_page_sets(folder):
    client = bare(folder)
    page = client.get(f"/?token={TOKEN}")
    assert page.status_code == 200
    assert f'content="{TOKEN}"' in page.text  # the page's own copy, for its API calls
    assert client.cookies.get(TOKEN_COOKIE) == TOKEN
    assert client.get("/static/main.js").status_code == 200  # by the cookie
    client.cookies.clear()
    assert client.get("/static/main.js").status_code == 401
    assert client.get("/api/session", headers={"X-Studio-Token": TOKEN}).status_code == 200


def test_an_oversized_body_is_refused_before_it_is_read(client, folder):
    big = {"data": "x" * (MAX_BODY + 10)}
    response = client.post("/api/save", json=big)
    assert response.status_code == 413
    assert "1,000,000 bytes" in response.json()["error"]
    assert (folder / "rled_avoidance.yaml").read_bytes() == PAPER.read_bytes()


def test_a_body_that_is_not_json_is_a_bad_request(client):
    response = client.post("/api/validate", content=b"{not json", headers={"X-Studio-Token": TOKEN})
    assert response.status_code == 400
    assert client.post("/api/validate", json=[1, 2]).status_code == 400
    assert client.post("/api/validate", json={}).json()["error"] == "expected the ruleset as 'data'"


@pytest.mark.parametrize("name", ["../outside.yaml", "/etc/passwd", "sub/../../x.yaml", ""])
def test_a_scenario_outside_the_folder_is_refused(client, name):
    response = client.post(
        "/api/replay", json={"data": data(client), "scenario": name or "/", "duration": 0.01}
    )
    assert response.status_code == 403
    assert "inside" in response.json()["error"] or "outside" in response.json()["error"]


def test_a_symbolic_link_leading_out_of_the_folder_is_refused(client, folder, tmp_path_factory):
    elsewhere = tmp_path_factory.mktemp("elsewhere") / "case.yaml"
    elsewhere.write_text("name: x\n", encoding="utf-8")
    os.symlink(elsewhere, folder / "link.yaml")
    response = client.post("/api/replay", json={"data": data(client), "scenario": "link.yaml"})
    assert response.status_code == 403
    assert "resolves outside" in response.json()["error"]


# -- reading and validating --------------------------------------------------------------------


def test_the_session_holds_the_files_data_with_infinities_as_yaml_spells_them(client, folder):
    body = client.get("/api/session").json()
    assert body["format"] == "yaml"
    assert body["target"] == str((folder / "rled_avoidance.yaml").resolve())
    assert body["data"]["inputs"]["d"]["terms"]["FL"] == {
        "type": "trapezoid",
        "a": "-.inf",
        "b": "-.inf",
        "c": -1.8,
        "d": -1.0,
    }
    assert body["scenarios"][0] == "paper_case1"


def test_validation_messages_are_those_of_fuzzyrled_validate_for_the_saved_file(client, folder):
    edited = data(client)
    edited["inputs"]["e"]["terms"]["Z"]["c"] = -0.5  # folds the triangle
    edited["inputs"]["d"]["range"] = [3, 1]
    answer = client.post("/api/validate", json={"data": edited}).json()
    assert answer["valid"] is False
    # the oracle: the CLI on the text that saving would write
    text = client.post("/api/diff", json={"data": edited}).json()["diff"]
    assert "c: -0.5}" in text
    candidate = folder / "candidate.yaml"
    source = (folder / "rled_avoidance.yaml").read_text(encoding="utf-8")
    candidate.write_text(
        source.replace("c: 0.3}", "c: -0.5}").replace("[-2.8, 2.8]", "[3, 1]"), encoding="utf-8"
    )
    result = CliRunner().invoke(cli, ["validate", str(candidate)])
    expected = result.stderr.replace(str(candidate), str(folder / "rled_avoidance.yaml"))
    assert [i["text"] for i in answer["issues"]] == expected.splitlines()
    assert [i["path"] for i in answer["issues"]] == [
        ["inputs", "d", "range"],
        ["inputs", "e", "terms", "Z"],
    ]
    assert answer["issues"][1]["line"] == 44


def test_a_broken_rule_is_reported_at_its_cell(client):
    edited = data(client)
    edited["rules"]["table"]["cells"]["SN"][2] = "RBB"
    issue = client.post("/api/validate", json={"data": edited}).json()["issues"][0]
    assert issue["path"] == ["rules", "table", "cells", "SN", 2]
    assert "unknown term of output 'F' 'RBB'" in issue["message"]
    assert "did you mean 'RB'" in issue["message"]
    assert issue["text"].startswith(f"{client.get('/api/session').json()['display']}:75:24:")


# -- evaluating ---------------------------------------------------------------------------------


def test_the_surface_is_the_controller_on_the_grid_and_rule_one_gives_its_corner(client):
    answer = client.post("/api/evaluate", json={"data": data(client), "view": {"n": 201}}).json()
    s = answer["surface"]
    assert (s["x_name"], s["y_name"], s["output"], s["n"]) == ("d", "e", "F", 201)
    z = floats(s["z"]).reshape(201, 201)
    assert s["x"][0] == -2.8 and s["y"][0] == -3.1416
    assert z[0, 0] == 0.5  # d far left and e big negative: rule 1 alone, LS = 0.5
    assert z[-1, -1] == -0.5  # the mirror image (antisymmetric table): FR and BP -> RS
    np.testing.assert_allclose(z, -z[::-1, ::-1], atol=1e-6)  # antisymmetry everywhere
    assert s["nofire_count"] == 0 and s["nofire"] == ""
    assert s["policy"] == {"no_fire": "default", "default": 0.0}


def test_a_missing_term_leaves_a_region_where_no_rule_fires(client):
    edited = data(client)
    del edited["inputs"]["d"]["terms"]["FR"]  # d > 1.8 now has no term
    for row in edited["rules"]["table"]["cells"].values():
        row.pop()
    s = client.post("/api/evaluate", json={"data": edited}).json()["surface"]
    nofire = np.frombuffer(base64.b64decode(s["nofire"]), dtype=np.uint8).reshape(201, 201)
    x = np.array(s["x"])
    assert nofire[:, x > 1.8].all() and not nofire[:, x < 1.8].any()
    z = floats(s["z"]).reshape(201, 201)
    assert (z[:, x > 1.8] == 0.0).all()  # the output's default


def test_dragging_z_changes_the_surface_only_where_e_meets_the_new_part_of_z(client):
    before = client.post("/api/evaluate", json={"data": data(client)}).json()["surface"]
    edited = data(client)
    edited["inputs"]["e"]["terms"]["Z"]["c"] = 0.35
    after = client.post("/api/evaluate", json={"data": edited}).json()["surface"]
    e = np.array(before["y"])
    changed = (floats(before["z"]) != floats(after["z"])).reshape(201, 201).any(axis=1)
    assert changed.any()
    assert (e[changed] > 0.0).all() and (e[changed] < 0.35).all()  # Z's membership grew there
    assert changed[(e > 0.01) & (e < 0.34)].all()


def test_the_rule_viewer_shows_the_rules_that_fire_with_their_degrees(client):
    view = {"point": {"d": -2.5, "e": 0.1}}
    v = client.post("/api/evaluate", json={"data": data(client), "view": view}).json()["viewer"]
    # e = 0.1: Z at 2/3, SP at 1/3; d = -2.5: FL at 1. Rules (Z, FL) -> Z and (SP, FL) -> RVS.
    assert [r["text"] for r in v["rules"]] == [
        "if e is Z and d is FL then F is Z",
        "if e is SP and d is FL then F is RVS",
    ]
    assert [r["strength"] for r in v["rules"]] == pytest.approx([2 / 3, 1 / 3])
    assert v["rules"][1]["props"][0] == {
        "variable": "e",
        "term": "SP",
        "hedges": [],
        "negated": False,
        "degree": pytest.approx(1 / 3),
    }
    assert v["rules"][1]["consequents"] == [
        {"output": "F", "term": "RVS", "degree": pytest.approx(1 / 3), "level": -0.25}
    ]
    assert v["outputs"]["F"] == pytest.approx((2 / 3 * 0 + 1 / 3 * -0.25) / 1.0)


def test_an_invalid_state_gives_its_issues_and_nothing_to_draw(client):
    edited = data(client)
    edited["rules"]["table"]["cells"]["Z"][0] = "NOPE"
    answer = client.post("/api/evaluate", json={"data": edited}).json()
    assert answer["valid"] is False and "surface" not in answer


def test_a_ruleset_off_the_table_path_gets_a_coarser_grid(tmp_path):
    session = open_session("tipper", tmp_path)
    client = TestClient(create_app(session, TOKEN), headers={"X-Studio-Token": TOKEN})
    s = client.post("/api/evaluate", json={"data": data(client)}).json()["surface"]
    assert s["n"] == 61 and len(s["x"]) == 61


# -- saving -------------------------------------------------------------------------------------


def test_saving_a_dragged_breakpoint_changes_that_number_only(client, folder):
    edited = data(client)
    edited["inputs"]["e"]["terms"]["Z"]["c"] = 0.35
    diff = client.post("/api/diff", json={"data": edited}).json()["diff"]
    lines = diff.splitlines()
    changes = [line for line in lines if line[:1] in "+-" and line[:3] not in ("+++", "---")]
    assert changes == [
        "-      Z:  {type: triangle, a: -0.3, b: 0.0, c: 0.3}                  # zero (ours)",
        "+      Z:  {type: triangle, a: -0.3, b: 0.0, c: 0.35}                  # zero (ours)",
    ]
    answer = client.post("/api/save", json={"data": edited})
    assert answer.status_code == 200
    saved = (folder / "rled_avoidance.yaml").read_text(encoding="utf-8")
    original = PAPER.read_text(encoding="utf-8")
    opcodes = difflib.SequenceMatcher(None, original, saved).get_opcodes()
    ops = [op for op in opcodes if op[0] != "equal"]
    assert [(op[0], original[op[1] : op[2]], saved[op[3] : op[4]]) for op in ops] == [
        ("insert", "", "5")
    ]
    result = CliRunner().invoke(cli, ["validate", str(folder / "rled_avoidance.yaml")])
    assert result.exit_code == 0, result.output
    assert read_yaml(saved).data["inputs"]["e"]["terms"]["Z"]["c"] == 0.35
    assert client.post("/api/diff", json={"data": edited}).json()["diff"] == ""  # the new base


def test_an_invalid_ruleset_is_never_saved(client, folder):
    edited = data(client)
    edited["rules"]["table"]["cells"]["SN"][2] = "RBB"
    answer = client.post("/api/save", json={"data": edited})
    assert answer.status_code == 422
    assert answer.json()["issues"][0]["path"] == ["rules", "table", "cells", "SN", 2]
    assert (folder / "rled_avoidance.yaml").read_bytes() == PAPER.read_bytes()


def test_a_file_changed_on_disk_is_not_overwritten(client, folder):
    target = folder / "rled_avoidance.yaml"
    target.write_text(PAPER.read_text(encoding="utf-8") + "# edited elsewhere\n", encoding="utf-8")
    edited = data(client)
    edited["inputs"]["e"]["terms"]["Z"]["c"] = 0.35
    answer = client.post("/api/save", json={"data": edited})
    assert answer.status_code == 409
    assert target.read_text(encoding="utf-8").endswith("# edited elsewhere\n")


def test_renaming_and_adding_terms_keeps_the_comments_of_the_other_entries(client, folder):
    edited = data(client)
    terms = edited["outputs"]["F"]["terms"]
    edited["outputs"]["F"]["terms"] = {("ZERO" if k == "Z" else k): v for k, v in terms.items()}
    for row in edited["rules"]["table"]["cells"].values():
        row[:] = ["ZERO" if c == "Z" else c for c in row]
    assert client.post("/api/save", json={"data": edited}).status_code == 200
    saved = (folder / "rled_avoidance.yaml").read_text(encoding="utf-8")
    comments = [line.split("#", 1)[1] for line in PAPER.read_text().splitlines() if "#" in line]
    assert comments == [line.split("#", 1)[1] for line in saved.splitlines() if "#" in line]
    assert "      ZERO:   {type: constant, value: 0.0}     # zero" in saved


@pytest.mark.parametrize(
    ("suffix", "head"), [("fll", "Engine:"), ("fis", "[System]"), ("fcl", "FUNCTION_BLOCK")]
)
def test_a_foreign_format_is_saved_in_its_own_format(tmp_path, suffix, head):
    from fuzzyrled.io.formats import convert, load

    file = tmp_path / f"tipper.{suffix}"
    convert(ROOT / "rulesets" / "tipper.yaml", file)
    session = open_session(str(file), tmp_path)
    client = TestClient(create_app(session, TOKEN), headers={"X-Studio-Token": TOKEN})
    edited = data(client)
    first = next(iter(edited["inputs"]["service"]["terms"]))
    term = edited["inputs"]["service"]["terms"][first]
    key = next(k for k in term if k != "type")
    term[key] = round(term[key] + 0.25, 6)
    assert client.post("/api/save", json={"data": edited}).status_code == 200
    reloaded = load(file).inputs["service"].terms[first]
    assert getattr(reloaded, key) == pytest.approx(term[key])
    assert head in file.read_text(encoding="utf-8")


def test_a_builtin_is_saved_to_the_working_directory_and_new_starts_a_table(tmp_path):
    session = open_session("rled_avoidance", tmp_path)
    assert session.target == (tmp_path / "rled_avoidance.yaml").resolve()
    starter = open_session("new", tmp_path)
    client = TestClient(create_app(starter, TOKEN), headers={"X-Studio-Token": TOKEN})
    assert client.post("/api/save", json={"data": data(client)}).status_code == 200
    result = CliRunner().invoke(cli, ["validate", str(tmp_path / "untitled.yaml")])
    assert result.exit_code == 0 and "9 rules" in result.output


# -- the replay --------------------------------------------------------------------------------


def test_the_replay_runs_the_edited_planner_and_returns_metrics_and_pictures(client):
    edited = data(client)
    body = {"data": edited, "scenario": "paper_case1", "duration": 0.3, "animation": False}
    answer = client.post("/api/replay", json=body)
    assert answer.status_code == 200, answer.text
    r = answer.json()
    assert r["scenario"] == "paper_case1" and r["status"] == "timeout"
    assert r["metrics"]["simulated_time_s"] == pytest.approx(0.3)
    assert base64.b64decode(r["workspace"]).startswith(b"\x89PNG")
    assert r["series"]["t"][0] == 0.0 and len(r["series"]["q_deg"]) == 2


def test_the_replay_uses_the_edited_rules_not_the_saved_ones(client):
    edited = data(client)
    for row in edited["rules"]["table"]["cells"].values():
        row[:] = ["Z"] * len(row)  # no force at all
    body = {"data": edited, "duration": 0.3, "animation": False}
    forces = client.post("/api/replay", json=body).json()["series"]["f_art"]
    assert np.abs(np.array(forces)).max() == 0.0
    assert copy.deepcopy(edited) != data(client)


def test_the_quick_sweep_reports_a_rate_over_its_samples(client):
    body = {"data": data(client), "samples": 2, "duration": 0.2}
    s = client.post("/api/sweep", json=body).json()
    assert s["samples"] == 2 and s["success"]["n"] == 2
    assert [r["status"] for r in s["rows"]] == ["timeout", "timeout"]
    too_many = client.post("/api/sweep", json={"data": data(client), "samples": 10_000})
    assert too_many.status_code == 400


def test_picking_another_point_reuses_the_compiled_state(client, monkeypatch):
    import fuzzyrled

    calls = []
    real = fuzzyrled.compile
    monkeypatch.setattr(fuzzyrled, "compile", lambda rs: calls.append(rs) or real(rs))
    edited = data(client)
    edited["inputs"]["e"]["terms"]["Z"]["c"] = 0.4
    for point in ({"d": 0.1, "e": 0.1}, {"d": -1.0, "e": 0.2}):
        viewer = client.post("/api/evaluate", json={"data": edited, "view": {"point": point}})
        assert viewer.json()["viewer"]["point"] == point
    assert len(calls) == 1


def test_data_that_is_no_ruleset_is_answered_with_messages_not_a_crash(client):
    answer = client.post("/api/validate", json={"data": "just a string"}).json()
    assert answer["valid"] is False
    assert "expected a mapping with name, inputs, outputs and rules" in answer["issues"][0]["text"]
    deep: list = []
    for _ in range(100):
        deep = [deep]
    refused = client.post("/api/validate", json={"data": deep})
    assert refused.status_code == 400 and "nested deeper than 64" in refused.json()["error"]
    nested = "[" * 100_000 + "]" * 100_000
    response = client.post("/api/validate", content=nested.encode())
    assert response.status_code == 400


@pytest.mark.parametrize("duration", [-1.0, 0.0, 1e9])
def test_a_replay_of_no_time_or_of_ages_is_refused(client, duration):
    body = {"data": data(client), "duration": duration}
    answer = client.post("/api/replay", json=body)
    assert answer.status_code == 400 and "duration: expected seconds in (0, 600]" in answer.text
