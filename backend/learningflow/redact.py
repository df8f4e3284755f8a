"""Secret-free views of settings objects, for pages that show the effective configuration.

One rule set for every settings class, so a secret added later is hidden without anyone listing it:
pydantic secret types, fields whose name has a secret word in it, and passwords inside URLs.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import PurePath
from typing import Any
from urllib.parse import parse_qsl, urlencode, urlsplit

from pydantic import BaseModel, SecretBytes, SecretStr

MASK = "***"
UNSET = "(not set)"
# Whole words of a field name (split at _ - . and case changes), so "max_tokens" stays visible
# while "secret_key", "admin_password", "api_token" and "apiKey" are hidden.
SECRET_WORDS = frozenset(
    {"key", "apikey", "secret", "password", "passwd", "pwd", "token", "credential", "credentials", "authorization"}
)
_WORD = re.compile(r"[A-Z]?[a-z0-9]+|[A-Z]+(?![a-z])")


def is_secret_name(name: str) -> bool:
    """Whether a field or parameter called `name` should never be shown.

    A name ending in `_env` ("api_key_env") holds the *name* of an environment variable, never its value."""
    words = [word.lower() for word in _WORD.findall(name)]
    return bool(words) and words[-1] != "env" and any(word in SECRET_WORDS for word in words)


def redact_url(value: str) -> str:
    """`scheme://user:pass@host/db` -> `scheme://user:***@host/db`; secret query parameters masked too."""
    if "://" not in value:
        return value
    try:
        parts = urlsplit(value)
        password = parts.password
    except ValueError:  # not a URL after all (e.g. a bad port): show nothing of it rather than guess
        return MASK
    netloc = parts.netloc
    if password is not None:
        userinfo, _, host = netloc.rpartition("@")
        netloc = f"{userinfo.partition(':')[0]}:{MASK}@{host}"
    query = parts.query
    if query:
        pairs = parse_qsl(query, keep_blank_values=True)
        if any(is_secret_name(k) for k, _ in pairs):
            query = urlencode([(k, MASK if is_secret_name(k) else v) for k, v in pairs], safe="*")
    if (netloc, query) == (parts.netloc, parts.query):
        return value
    # by hand: urlunsplit would drop the "//" of an empty host (sqlite:////path)
    return (
        f"{parts.scheme}://{netloc}{parts.path}"
        + (f"?{query}" if query else "")
        + (f"#{parts.fragment}" if parts.fragment else "")
    )


def redact(value: Any, name: str = "") -> Any:
    """A JSON-like copy of `value` (a settings model, mapping, list or scalar) with every secret masked.

    `name` is the field the value sits in; a set secret shows as MASK, an empty one as UNSET.
    """
    if isinstance(value, SecretStr | SecretBytes):
        return MASK if value.get_secret_value() else UNSET
    if is_secret_name(name):
        return UNSET if value in (None, "", b"") else MASK  # whatever its type: a dict of keys is masked whole
    if isinstance(value, BaseModel):
        return {field: redact(getattr(value, field), field) for field in type(value).model_fields}
    if isinstance(value, Mapping):
        return {str(k): redact(v, str(k)) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        return [redact(item) for item in value]
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, str):
        return redact_url(value)
    return value
