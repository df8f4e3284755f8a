"""Browser-test helpers shared by the e2e modules."""

from __future__ import annotations

from playwright.sync_api import TimeoutError as PlaywrightTimeout


def signed_in_page(browser, stack, path: str | None = "/", width: int = 1280, username=None, password=None):
    """A new 1280 x 900 page (or `width` wide), signed in, at `path` (None: where login lands), and the list the
    page's uncaught script errors are collected in (tests end with `assert errors == []`)."""
    page = browser.new_page(viewport={"width": width, "height": 900})
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    stack.login(page, username, password)
    if path is not None:
        page.goto(stack.base_url + path)
    return page, errors


def click_for_response(page, locator, url_pattern: str, attempts: int = 3):
    """Click `locator` until the request it sends answers (returns that response).

    The reward diff above the review buttons re-measures its line heights a frame or more after it first
    shows (a slow machine makes that later), which moves the buttons: a click aimed before the move lands
    beside the button. A button that does nothing fails every attempt."""
    for attempt in range(attempts):
        try:
            with page.expect_response(url_pattern, timeout=15_000) as response:
                locator.click()
            return response.value
        except PlaywrightTimeout:
            if attempt == attempts - 1:
                raise
