"""extract_reward_code: exactly one ```python block, otherwise a reason the model can act on."""

from __future__ import annotations

import pytest
from learningflow.reward import RewardCodeError, extract_reward_code

CODE = "def reward(state):\n    return 1.0, {'a': 1.0}\n"


def test_one_block_is_extracted() -> None:
    text = f"Here is the reward.\n\n```python\n{CODE}```\n\nIt rewards progress."
    assert extract_reward_code(text) == CODE


def test_py_tag_and_trailing_spaces_are_accepted() -> None:
    assert extract_reward_code(f"```py  \n{CODE}```  \n") == CODE


def test_other_blocks_do_not_count() -> None:
    text = f'```json\n{{"a": 1}}\n```\n```python\n{CODE}```\n'
    assert extract_reward_code(text) == CODE


def test_no_block_is_an_error() -> None:
    with pytest.raises(RewardCodeError, match="no ```python block"):
        extract_reward_code(CODE)


def test_untagged_block_is_named_in_the_error() -> None:
    with pytest.raises(RewardCodeError, match="untagged"):
        extract_reward_code(f"```\n{CODE}```\n")


def test_two_blocks_are_an_error() -> None:
    text = f"```python\n{CODE}```\nor\n```python\n{CODE}```\n"
    with pytest.raises(RewardCodeError, match="found 2 ```python blocks") as info:
        extract_reward_code(text)
    assert info.value.lineno == 6


def test_unclosed_block_is_an_error() -> None:
    with pytest.raises(RewardCodeError, match="never closed"):
        extract_reward_code(f"```python\n{CODE}")
