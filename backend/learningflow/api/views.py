"""The row views the routes use; they live with the reports (`learningflow.reports.views`), which need them too."""

from learningflow.reports.views import (
    agent_call_view,
    agent_calls,
    audit_trail,
    decision_view,
    decisions,
    evaluation_view,
    latest_proposal,
    proposal_view,
    proposals,
    run_agent_calls,
    run_view,
)

__all__ = [
    "agent_call_view",
    "agent_calls",
    "audit_trail",
    "decision_view",
    "decisions",
    "evaluation_view",
    "latest_proposal",
    "proposal_view",
    "proposals",
    "run_agent_calls",
    "run_view",
]
