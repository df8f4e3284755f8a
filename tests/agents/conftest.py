"""One live stack for the agent-team tests (package scope), its worker pointed at a local OpenAI test server."""

from __future__ import annotations

import json

import pytest

from tests.support.openai_server import CURRICULUM_JSON, PLAIN_TEXT, REWARD_OK, OpenAITestServer
from tests.support.stack import running_stack

LLM_KEY_ENV = "LF_TEST_LLM_KEY"
LLM_KEY = "sk-test-5d1e9b-agent-team-never-store-me"
LLM_TIMEOUT_S = 1.0  # s per HTTP attempt of the worker's LLM calls
# What the "replay" team answers: one recorded planning round (the shape of exported AgentCall rows).
REPLAY_TRANSCRIPT = [
    {"role": "curriculum_analysis", "response": PLAIN_TEXT, "prompt": "(recorded)"},
    {"role": "curriculum_generation", "response": CURRICULUM_JSON, "prompt": "(recorded)"},
    {"role": "reward_analysis", "response": PLAIN_TEXT, "prompt": "(recorded)"},
    {"role": "reward_generation", "response": REWARD_OK, "prompt": "(recorded)", "model": "recorded-model"},
]


@pytest.fixture(scope="package")
def llm_server():
    """The OpenAI-compatible server in this process; tests script it through the `server` fixture."""
    with OpenAITestServer() as server:
        yield server


@pytest.fixture
def server(llm_server):
    """The test server with an empty script; each test must use every reply it scripts."""
    llm_server.reset()
    yield llm_server
    assert llm_server.remaining == 0, "the planning round asked fewer times than scripted"


@pytest.fixture(scope="package")
def agent_stack(tmp_path_factory, llm_server):
    """Worker + web server on SQLite; the "openai" team reaches `llm_server` with a test key."""
    root = tmp_path_factory.mktemp("agent-team")
    transcript = root / "transcript.json"
    transcript.write_text(json.dumps(REPLAY_TRANSCRIPT))
    env = {
        "LEARNINGFLOW_LLM_REPLAY_TRANSCRIPT": str(transcript),
        "LEARNINGFLOW_LLM_BASE_URL": llm_server.base_url,
        "LEARNINGFLOW_LLM_MODEL": "test-model",
        "LEARNINGFLOW_LLM_API_KEY_ENV": LLM_KEY_ENV,
        LLM_KEY_ENV: LLM_KEY,
        "LEARNINGFLOW_LLM_TIMEOUT_S": str(LLM_TIMEOUT_S),
        "LEARNINGFLOW_LLM_MAX_RETRIES": "1",
        "LEARNINGFLOW_LLM_BACKOFF_INITIAL_S": "0.01",
        "LEARNINGFLOW_LLM_BACKOFF_MAX_S": "0.05",
        "LEARNINGFLOW_REPLAN_BACKOFF_S": "0.2",  # a failed auto round re-plans after 0.2 s, 0.4 s, ...
        "LEARNINGFLOW_LLM_PRICES": '{"test-model": {"prompt_per_1k": 0.5, "completion_per_1k": 1.5}}',
    }
    with running_stack(root / "data", env) as stack:
        yield stack
