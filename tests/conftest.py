"""Shared fixtures: one EGL context per session, a renderer per test, and a
check that GL reports no error before and after every test that touches it.

In CI (``CI=true``) a skipped test is a failure: everything must run there.
"""

from __future__ import annotations

import os

import pytest

import shadelab


@pytest.fixture(scope="session")
def gl_context():
    try:
        ctx = shadelab.create_context(backend="egl")
    except shadelab.ContextUnavailable as exc:  # pragma: no cover - CI always has EGL
        pytest.skip(f"no EGL context: {exc}")
    yield ctx
    ctx.release()


@pytest.fixture
def renderer(gl_context):
    """A 64x64 RGBA8 renderer on the session context; checks glGetError around the test."""
    assert gl_context.ctx.error == "GL_NO_ERROR"
    r = shadelab.Renderer((64, 64), context=gl_context)
    yield r
    r.release()
    assert gl_context.ctx.error == "GL_NO_ERROR"


@pytest.fixture
def make_renderer(gl_context):
    """Factory: ``make_renderer(size, dtype=..., samples=..., hdr=...)`` on the session context."""
    made = []

    def make(size=(64, 64), **kw):
        r = shadelab.Renderer(size, context=gl_context, **kw)
        made.append(r)
        return r

    assert gl_context.ctx.error == "GL_NO_ERROR"
    yield make
    for r in made:
        r.release()
    assert gl_context.ctx.error == "GL_NO_ERROR"


def pytest_collectreport(report):
    pass


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    if os.environ.get("CI", "").lower() in ("1", "true", "yes") and rep.skipped:
        reason = rep.longrepr[-1] if isinstance(rep.longrepr, tuple) else rep.longrepr
        rep.outcome = "failed"
        rep.longrepr = f"skipped in CI, which must run everything: {reason}"
