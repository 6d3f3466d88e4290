"""The survey after the study: validation (4xx) and storage apart from the labels."""

from __future__ import annotations

import json

import pytest

from sdp_torchrl.human import AnswerJournal, ParticipantForm, cs_background, validate_form
from tests.human.test_server import request

GOOD = {"age_range": "25-30", "gender": "female", "education": "bachelors",
        "expertise": "non_cs", "ethnicity": ["east_asian", "white"]}


@pytest.fixture
def form(tmp_path):
    app = ParticipantForm(tmp_path / "p01", "p01", port=0, token="tok")
    app.start()
    yield app
    app.close()


def post(app, body, token="tok"):
    raw = body if isinstance(body, bytes) else json.dumps(body).encode()
    return request(app, "POST", f"/api/participant?token={token}", raw,
                   {"Content-Type": "application/json", "Content-Length": str(len(raw))})[0]


def test_the_page_and_the_api_need_the_token(form):
    assert request(form, "GET", "/")[0] == 403
    assert request(form, "GET", "/?token=wrong")[0] == 403
    status, body, _ = request(form, "GET", "/?token=tok")
    assert status == 200 and b"prefer not to say" in body
    assert post(form, GOOD, token="wrong") == 403
    assert not form.submitted


@pytest.mark.parametrize("change", [
    {"age_range": "12-17"}, {"age_range": None}, {"gender": ""}, {"education": "phd!"},
    {"expertise": "cs"}, {"ethnicity": "white"}, {"ethnicity": []},
    {"ethnicity": ["white", "white"]}, {"ethnicity": ["white", "prefer_not_to_say"]},
    {"ethnicity": ["martian"]}, {"name": "Alice"},
])
def test_bad_values_are_refused_with_400_and_nothing_is_stored(form, change):
    assert post(form, {**GOOD, **change}) == 400
    assert not form.submitted


def test_malformed_requests_are_refused(form):
    assert post(form, b"{not json") == 400
    assert post(form, [GOOD]) == 400
    assert request(form, "POST", "/api/answer?token=tok", b"{}",
                   {"Content-Type": "application/json", "Content-Length": "2"})[0] == 404
    assert request(form, "POST", "/api/participant?token=tok", b"{}",
                   {"Content-Type": "text/plain", "Content-Length": "2"})[0] == 415


def test_a_submission_is_stored_apart_from_the_labels_once(form, tmp_path):
    study = tmp_path / "p01"
    journal = AnswerJournal(study / "run_A" / "human" / "answers.jsonl")
    journal.record(0, "first", time_taken_s=1.0)
    journal.close()
    before = (study / "run_A" / "human" / "answers.jsonl").read_bytes()
    assert post(form, GOOD) == 200 and form.done.is_set()
    record = json.loads((study / "participant.json").read_text())
    assert record["participant"] == "p01" and record["ethnicity"] == ["east_asian", "white"]
    assert {k: record[k] for k in GOOD if k != "ethnicity"} == {
        k: v for k, v in GOOD.items() if k != "ethnicity"}
    assert (study / "run_A" / "human" / "answers.jsonl").read_bytes() == before
    assert post(form, {**GOOD, "gender": "male"}) == 409  # the first answers stand
    assert json.loads((study / "participant.json").read_text())["gender"] == "female"


def test_every_question_can_be_declined():
    declined = {k: "prefer_not_to_say" for k in GOOD} | {"ethnicity": ["prefer_not_to_say"]}
    record = validate_form(declined)
    assert record["expertise"] == "prefer_not_to_say" and cs_background(record) is None


@pytest.mark.parametrize("expertise, group", [("ai_ml", "CS"), ("other_cs", "CS"),
                                              ("non_cs", "Non-CS")])
def test_cs_background_groups_as_the_paper_table(expertise, group):
    assert cs_background(validate_form({**GOOD, "expertise": expertise})) == group
