"""Session._command, the retry loop behind arming and starting: a start whose acks were all lost
may have been taken, and a vehicle that flew the whole mission before the retry (landed,
disarmed) refuses that retry; MAVSDK retries inside one call, so even the first answer seen
can be that refusal. Evidence that the vehicle obeyed (for the start: a MISSION_ITEM_REACHED
heard since the first attempt) counts as success; without it a refusal stays a refusal.
Scripted answers stand in for MAVSDK: no link, no vehicle."""

from __future__ import annotations

import enum
from collections.abc import Callable
from typing import Any

import pytest

from mission.fly.upload import Deadline, LinkError, Session


class Answer(enum.Enum):
    SUCCESS = 0
    TIMEOUT = 1
    DENIED = 2


def _scripted(*answers: Answer) -> tuple[Callable[[Callable[..., None]], None], list[Answer]]:
    """A begin() that answers its n-th call with answers[n] (the last one repeated); and the log."""
    sent: list[Answer] = []

    def begin(callback: Callable[..., Any]) -> None:
        answer = answers[min(len(sent), len(answers) - 1)]
        sent.append(answer)
        callback(answer)

    return begin, sent


def _command(*answers: Answer, heard_from: int | None, seconds: float = 5.0) -> list[Answer]:
    """The answers sent until _command returned; MISSION_ITEM_REACHED heard from the attempt
    numbered heard_from (1: the first) on, or never (None)."""
    session = Session.__new__(Session)  # only the deadline: no MAVSDK behind it
    session.deadline = Deadline(seconds)
    begin, sent = _scripted(*answers)

    def taken() -> bool:
        return heard_from is not None and len(sent) >= heard_from

    answered = session._command("start the mission", begin, Answer.SUCCESS, Answer.TIMEOUT, taken)
    assert answered == (sent[-1] == Answer.SUCCESS)  # False: taken as obeyed on evidence
    return sent


def test_a_refused_retry_after_a_lost_start_counts_when_the_vehicle_flew_it():
    assert _command(Answer.TIMEOUT, Answer.DENIED, heard_from=2) == [Answer.TIMEOUT, Answer.DENIED]


def test_a_refused_retry_without_evidence_is_a_refusal():
    with pytest.raises(LinkError, match="refused to start the mission: DENIED"):
        _command(Answer.TIMEOUT, Answer.DENIED, heard_from=None)


def test_a_first_answer_that_refuses_counts_when_the_vehicle_flew_it():
    assert _command(Answer.DENIED, heard_from=1) == [Answer.DENIED]


def test_a_first_answer_that_refuses_without_evidence_is_a_refusal():
    with pytest.raises(LinkError, match="refused to start the mission: DENIED"):
        _command(Answer.DENIED, heard_from=None)


def test_an_unanswered_attempt_counts_once_the_vehicle_flies_it():
    assert _command(Answer.TIMEOUT, heard_from=1, seconds=0.2) == [Answer.TIMEOUT]


def test_unanswered_to_the_end_without_evidence_times_out():
    with pytest.raises(LinkError, match="timed out"):
        _command(Answer.TIMEOUT, heard_from=None, seconds=0.2)


def test_an_answered_command_needs_no_evidence():
    assert _command(Answer.SUCCESS, heard_from=None) == [Answer.SUCCESS]
