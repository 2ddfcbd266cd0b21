"""bt_nav errors survive pickling, so failures in experiment workers reach the user intact."""

from __future__ import annotations

import pickle

from bt_nav.errors import BehaviourError, LocatedProblem, SourceLocation, TreeLoadError, WorldLoadError


def test_file_errors_round_trip_through_pickle() -> None:
    problem = LocatedProblem(SourceLocation("trees/x.yaml", 12, 7), "unknown node type 'go_to_wayponit'")
    for error in (TreeLoadError([problem]), WorldLoadError([problem, problem])):
        copy = pickle.loads(pickle.dumps(error))
        assert type(copy) is type(error)
        assert copy.problems == error.problems
        assert str(copy) == str(error)


def test_behaviour_errors_round_trip_through_pickle() -> None:
    error = BehaviourError("GoToWaypoint", ZeroDivisionError("boom"))
    copy = pickle.loads(pickle.dumps(error))
    assert copy.behaviour_name == "GoToWaypoint"
    assert str(copy) == "behaviour 'GoToWaypoint' raised ZeroDivisionError: boom"
