"""The agent team: analysis, generation and reflection agents over the run memory."""
