"""The review-page bundle (frontend/static/build/review.js) in a real headless Chromium.

The bundle is built from npm by `make assets` (= `cd frontend && npm ci && npm run build`).
These tests load it into a blank local page (no server, every network request refused) and
check the `window.LFReview` API the review page uses: the side-by-side and unified diff
views, the Python editor, and the sandbox-error markers.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parents[2]
BUNDLE = ROOT / "frontend" / "static" / "build" / "review.js"
CHROMIUM = Path("/usr/bin/chromium")
LAUNCH_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking"]

PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>LFReview test</title></head>
<body>
  <button id="before">before</button>
  <div id="merge"></div>
  <div id="unified"></div>
  <div id="editor"></div>
  <button id="after">after</button>
</body></html>"""

ORIGINAL = """def reward(state):
    speed = state["v"]
    return speed, {"speed": speed}
"""

MODIFIED = """def reward(state):
    speed = 0.5 * state["v"]
    return speed, {"speed": speed}
"""


@pytest.fixture(scope="module")
def browser():
    if not BUNDLE.is_file():
        pytest.fail(
            f"{BUNDLE.relative_to(ROOT)} is missing: build the front-end assets first with "
            "`make assets` (or `cd frontend && npm ci && npm run build`)",
            pytrace=False,
        )
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:  # pragma: no cover - environment problem, not a code problem
        pytest.fail(
            "the Python package `playwright` is missing: install the test extras (`pip install -e '.[test]'`)",
            pytrace=False,
        )
    if not CHROMIUM.exists() and not shutil.which("chromium"):
        pytest.fail("Chromium is missing: `apt-get install -y chromium`", pytrace=False)
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=LAUNCH_ARGS)
        yield b
        b.close()


@pytest.fixture()
def page(browser):
    ctx = browser.new_context(viewport={"width": 1280, "height": 900})
    pg = ctx.new_page()
    external: list[str] = []
    errors: list[str] = []

    def refuse(route):
        external.append(route.request.url)
        route.abort()

    # The bundle must be self-contained: any request it makes is refused and recorded.
    pg.route("**/*", refuse)
    pg.on("pageerror", lambda exc: errors.append(str(exc)))
    pg.set_content(PAGE)
    pg.add_script_tag(path=str(BUNDLE))
    yield pg
    assert not errors, f"JavaScript errors: {errors}"
    assert not external, f"the bundle fetched from the network: {external}"
    ctx.close()


def test_api_shape(page):
    kinds = page.evaluate(
        """() => Object.fromEntries(
            ['mergeView', 'unifiedView', 'editor', 'markError', 'clearErrors']
              .map(k => [k, typeof (window.LFReview || {})[k]]))"""
    )
    assert kinds == dict.fromkeys(kinds, "function"), kinds
    assert len(kinds) == 5


def test_merge_view_shows_both_sides_with_changes_marked(page):
    page.evaluate(
        """([original, modified]) => {
            window.mv = LFReview.mergeView(document.getElementById('merge'), {original, modified});
        }""",
        [ORIGINAL, MODIFIED],
    )
    a = page.locator("#merge .cm-merge-a")
    b = page.locator("#merge .cm-merge-b")
    assert "speed = state" in a.locator(".cm-content").inner_text()
    assert "speed = 0.5 * state" in b.locator(".cm-content").inner_text()
    # Exactly the changed line is marked on each side.
    assert a.locator(".cm-changedLine").all_inner_texts() == ['    speed = state["v"]']
    assert b.locator(".cm-changedLine").all_inner_texts() == ['    speed = 0.5 * state["v"]']
    assert b.locator(".cm-changedText").count() >= 1
    # Python highlighting: the keyword `def` sits in its own styled token.
    assert page.locator("#merge .cm-merge-b .cm-line span", has_text="def").count() >= 1
    # Read-only on both sides.
    assert page.locator('#merge .cm-content[contenteditable="true"]').count() == 0
    page.evaluate("() => window.mv.destroy()")
    assert page.locator("#merge .cm-editor").count() == 0


def test_unified_view_shows_deleted_and_inserted_lines(page):
    page.evaluate(
        """([original, modified]) => {
            window.uv = LFReview.unifiedView(document.getElementById('unified'),
                                             {original, modified});
        }""",
        [ORIGINAL, MODIFIED],
    )
    deleted = page.locator("#unified .cm-deletedChunk")
    assert deleted.count() == 1
    assert 'speed = state["v"]' in deleted.inner_text()
    changed = page.locator("#unified .cm-content .cm-changedLine").all_inner_texts()
    assert changed == ['    speed = 0.5 * state["v"]']
    assert page.locator('#unified .cm-content[contenteditable="true"]').count() == 0
    page.evaluate("() => window.uv.destroy()")
    assert page.locator("#unified .cm-editor").count() == 0


def _make_editor(page, doc=""):
    page.evaluate(
        """(doc) => {
            window.changes = [];
            window.ed = LFReview.editor(document.getElementById('editor'),
                                        {doc, onChange: t => window.changes.push(t)});
        }""",
        doc,
    )


def test_editor_round_trips_typed_text(page):
    _make_editor(page)
    assert page.locator("#editor .cm-lineNumbers").count() == 1
    page.evaluate("() => window.ed.focus()")
    page.keyboard.type("def f(x):")
    page.keyboard.press("Enter")  # auto-indents after the colon
    page.keyboard.type("return x")
    expected = "def f(x):\n    return x"
    assert page.evaluate("() => window.ed.getValue()") == expected
    assert page.evaluate("() => window.changes.at(-1)") == expected
    # Python highlighting of the typed keyword.
    assert page.locator("#editor .cm-line span", has_text="def").count() >= 1

    # Tab indents (does not leave the editor); Escape then Tab leaves it.
    page.keyboard.press("Home")
    page.keyboard.press("Tab")
    assert page.evaluate("() => window.ed.getValue()").endswith("\n        return x")
    assert page.evaluate("() => document.activeElement.closest('#editor') !== null")
    page.keyboard.press("Escape")
    page.keyboard.press("Tab")
    assert page.evaluate("() => document.activeElement.id") == "after"

    # setValue replaces the text without calling onChange.
    n = page.evaluate("() => window.changes.length")
    page.evaluate("() => window.ed.setValue('x = (1, 2)\\n')")
    assert page.evaluate("() => window.ed.getValue()") == "x = (1, 2)\n"
    assert page.evaluate("() => window.changes.length") == n


def test_editor_bracket_matching(page):
    _make_editor(page, "x = (1, [2, 3])\n")
    # The cursor before "(" marks it and its ")". CodeMirror matches on the syntax tree, which it parses in the
    # background, and re-marks only when the selection moves: on a loaded machine the first move can come before
    # the parse (the bracket then shows as unmatched), so place the cursor again until the tree is there.
    page.wait_for_function(
        """() => {
            window.ed.focus();
            window.ed.view.dispatch({selection: {anchor: 4}});
            return document.querySelectorAll('#editor .cm-matchingBracket').length === 2;
        }""",
        timeout=10_000,
    )
    assert page.locator("#editor .cm-matchingBracket").all_inner_texts() == ["(", ")"]
    assert page.locator("#editor .cm-nonmatchingBracket").count() == 0


def test_mark_error_shows_message_and_clears(page):
    _make_editor(page, "def reward(state):\n    return (1,\n")
    page.evaluate("() => LFReview.markError(window.ed, 2, \"SyntaxError: '(' was never closed\")")
    message = page.locator("#editor .cm-lf-errorMessage")
    assert message.count() == 1
    assert message.get_attribute("role") == "alert"
    assert "SyntaxError: '(' was never closed" in message.inner_text()
    assert "Line 2" in message.inner_text()
    assert page.locator("#editor .cm-lf-errorLine").all_inner_texts() == ["    return (1,"]
    # The message is a widget, not part of the code.
    assert page.evaluate("() => window.ed.getValue()") == "def reward(state):\n    return (1,\n"
    # Out-of-range line numbers are clamped to the document.
    page.evaluate("() => LFReview.markError(window.ed, 99, 'past the end')")
    assert page.locator("#editor .cm-lf-errorMessage").count() == 2
    page.evaluate("() => LFReview.clearErrors(window.ed)")
    assert page.locator("#editor .cm-lf-errorMessage").count() == 0
    assert page.locator("#editor .cm-lf-errorLine").count() == 0
