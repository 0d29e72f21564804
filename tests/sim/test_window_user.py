"""The window's person (`priamos.sim.users.window_user`), its keys sent as MuJoCo's viewer would
send
them, the window a stand-in for MuJoCo's viewer handle (the real window: test_refine_window)."""

from __future__ import annotations

import contextlib
import threading

import numpy as np
import pytest
from test_teleop import _viewer_bindings
from test_viewer import FakeHandle

from priamos.sim import suite
from priamos.sim.users import window_user as wu
from priamos.sim.users.person import ABORT_LABEL, YES_NO
from priamos.sim.window import teleop, viewer


@contextlib.contextmanager
def stand_in_window(env, key_callback=None):
    shown = viewer.TaskViewer(env.physics, "follow", viewer.FollowCamera())
    shown.handle = FakeHandle(env.physics.model.ptr)
    yield shown


class Person:
    """Presses keys once the window shows what was asked (a frame drawn after the prompt)."""

    def __init__(self, answers: dict[str, list[int]]) -> None:
        self.answers = answers
        self.user: wu.WindowUser | None = None
        self.shown: list[list[tuple]] = []  # the window's texts when each answer was given
        self.said: list[str] = []

    def say(self, line: str) -> None:
        self.said.append(line)
        for prefix, keys in self.answers.items():
            if line.startswith(prefix):
                handle = self.user.viewer.handle
                threading.Thread(target=self._press, args=(handle, handle.syncs, keys)).start()

    def _press(self, handle, syncs: int, keys: list[int]) -> None:
        while handle.syncs < syncs + 2:  # the prompt's frame is on the screen
            threading.Event().wait(0.01)
        self.shown.append(list(handle.texts))
        for key in keys:
            self.user.on_key(key)


def _user(person: Person, **config) -> wu.WindowUser:
    user = wu.WindowUser(
        wu.WindowConfig(pace=0.0, frame=0.01, **config), say=person.say, open_window=stand_in_window
    )
    person.user = user
    env = suite.load("corner_l", {"random": 0, "end_at_goal": False})
    env.reset()
    user.begin(env)
    return user


def _top_right(texts: list[tuple]) -> str:
    return "\n".join(t[2] for t in texts if t[1] == viewer.CORNERS["top right"])


def _top_left(texts: list[tuple]) -> str:
    return "\n".join(f"{t[2]}\n{t[3]}" for t in texts if t[1] == viewer.CORNERS["top left"])


def test_window_keys_keep_clear_of_the_viewers_own_bindings():
    ours = {*wu.KEY_STOP, *wu.PREVIOUS, *wu.NEXT, *teleop.KEEP, *teleop.MOVES}
    ours |= {*teleop.FASTER, *teleop.SLOWER, viewer.KEY_VIEW}
    assert not ours & _viewer_bindings()
    assert teleop.KEY_ESCAPE not in ours  # MuJoCo's Escape frees the camera


def test_a_question_is_shown_in_the_window_and_answered_by_keys():
    question, _ = ABORT_LABEL
    person = Person({"question:": [teleop.KEY_RIGHT, teleop.KEY_RIGHT, teleop.KEY_KP_ENTER]})
    user = _user(person)
    assert user.abort_label() is None  # the third option: neither
    shown = person.shown[0]
    assert question in _top_right(shown) and "[ a goal state ]" in _top_right(shown)
    assert "choose" in _top_left(shown)  # the keys of this question, not the run's
    assert user.answers[-1] == {"step": 0, "question": "abort_label", "answer": None, "how": "key"}
    assert any("you answered: neither" in t.right for t in user.overlay())
    user.close()


def test_the_evaluation_moves_along_a_visible_scale_and_enter_confirms():
    keys = [teleop.KEY_LEFT] * 12 + [teleop.KEY_RIGHT] * 3 + [teleop.KEY_ENTER]
    person = Person({"evaluation:": keys})
    user = _user(person)
    assert user.evaluate() == pytest.approx(-0.25)  # clamped at -1, then three steps up
    scale = _top_right(person.shown[0])
    assert "[+0.00]" in scale and "-1.00" in scale and "+1.00" in scale  # it starts in the middle
    assert wu.scale_line(wu.scale_values(9), 3).count("[") == 1
    assert "[-0.25]" in wu.scale_line(wu.scale_values(9), 3)
    user.close()


def test_a_new_situation_takes_the_persons_movement_with_the_teleop_step_sizes():
    person = Person({"drive: new situation": [teleop.KEY_EQUAL, teleop.KEY_HOME]})
    user = _user(person)
    cloned = np.array([0.2, -0.1, -0.1])
    action = user.new_situation(np.zeros(4), cloned)
    np.testing.assert_allclose(action, [0, 0, np.deg2rad(20)])  # one size up: 20 degrees
    assert "new situation: show me" in _top_right(person.shown[0])
    assert "Up / Down" in _top_left(person.shown[0])
    assert user.answers[-1]["action"] == pytest.approx([0, 0, np.deg2rad(20)])
    # Enter keeps the cloned action: the protocol gets None.
    person.answers = {"drive: new situation": [teleop.KEY_ENTER]}
    assert user.new_situation(np.zeros(4), cloned) is None
    assert user.answers[-1]["how"] == "key" and user.answers[-1]["answer"] is None
    user.close()


def test_no_key_in_a_new_situation_keeps_the_cloned_action_and_says_so():
    person = Person({})
    user = _user(person, answer_timeout=0.3)
    assert user.new_situation(np.zeros(4), np.array([0.1, 0.0, 0.0])) is None
    assert user.answers[-1]["how"] == "timeout"
    message = " ".join(t.right for t in user.overlay())
    assert "no key in 0 s: kept the skill's forward 0.10 m" in message
    user.close()


def test_the_stop_key_stops_the_robot_before_its_next_action():
    person = Person({})
    user = _user(person)
    assert not user.abort(0, np.zeros(3))
    user.on_key(teleop.KEY_DELETE)
    assert user.abort(1, np.zeros(3)) and user.reason == "person"
    assert user.answers[-1]["question"] == "stop" and user.answers[-1]["step"] == 1
    user.close()


def test_the_overlay_shows_trial_step_next_action_and_expectation():
    person = Person({})
    user = _user(person)
    user.follow(0, np.array([0.1, 0.0, 0.0]), 0.42)
    assert not user.abort(0, np.array([0.1, 0.0, 0.0]))
    status = next(t for t in user.overlay() if t.corner == "bottom left")
    assert status.left.split("\n")[:4] == ["trial", "step", "C_S does next", "r_S expects"]
    values = status.right.split("\n")
    assert values[0] == "1" and values[1] == "1" and values[2] == "forward 0.10 m"
    assert values[3].startswith("+0.42")
    assert user.viewer.handle.user_scn.ngeom == 24  # the sonar beams
    user.close()


def test_closing_the_window_stops_the_refinement():
    person = Person({})
    user = _user(person)
    user.viewer.handle.is_running = lambda: False
    with pytest.raises(wu.WindowClosed):
        user.choose("go on from here?", YES_NO)


@pytest.mark.parametrize(
    "change, named",
    [
        ({"pace": -1.0}, "pace"),
        ({"answer_timeout": 0.0}, "answer_timeout"),
        ({"scale_steps": 8}, "scale_steps"),
    ],
)
def test_bad_settings_name_themselves(change, named):
    with pytest.raises(ValueError, match=named):
        wu.WindowConfig(**change)
