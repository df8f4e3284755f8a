"""The run state machine: create, plan, review (approve / edit / reject), train a stage, controls, finish.

Every transition is one database transaction; follow-up work is handed to a Dispatcher (Celery in
production) after the commit, so no task ever waits for a person. One module per job: `errors`
(refusals and row lookups), `state` (state changes and the stage-boundary rule), `memory` (the agents'
memory from the stored rows), `planning`, `review`, `recovery` (failed rounds), `controls`, `training`.
"""

from learningflow.runs.controls import control_run
from learningflow.runs.deletion import delete_run
from learningflow.runs.dispatch import Dispatcher
from learningflow.runs.errors import Conflict, Invalid, NotFound, RejectedEdit, WorkflowError, get_row, get_run
from learningflow.runs.memory import build_memory
from learningflow.runs.planning import create_run, plan
from learningflow.runs.recovery import replan
from learningflow.runs.review import approve, reject, set_approval_mode
from learningflow.runs.state import TERMINAL_STATES, open_failure, progress, set_state, stage_done
from learningflow.runs.training import run_stage

__all__ = [
    "TERMINAL_STATES",
    "Conflict",
    "Dispatcher",
    "Invalid",
    "NotFound",
    "RejectedEdit",
    "WorkflowError",
    "approve",
    "build_memory",
    "control_run",
    "create_run",
    "delete_run",
    "get_row",
    "get_run",
    "plan",
    "open_failure",
    "progress",
    "reject",
    "replan",
    "run_stage",
    "set_approval_mode",
    "set_state",
    "stage_done",
]
