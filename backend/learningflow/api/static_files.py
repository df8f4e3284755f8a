"""Static files with cache headers: a content-hashed URL (`?v=`, from `templating.asset`) never changes, so
browsers keep it a year without asking again; any other URL is revalidated (ETag) on every load."""

from __future__ import annotations

from starlette.staticfiles import StaticFiles
from starlette.types import Scope

IMMUTABLE = "public, max-age=31536000, immutable"


class HashedStatic(StaticFiles):
    async def get_response(self, path: str, scope: Scope):
        response = await super().get_response(path, scope)
        hashed = b"v=" in scope.get("query_string", b"")
        if response.status_code == 200:
            response.headers["Cache-Control"] = IMMUTABLE if hashed else "no-cache"
        return response
