"""The `learningflow` command."""
