"""Shared fixtures: one EGL context per session, a renderer per test, and a
check that GL reports no error before and after every test that touches it.

Tests marked ``osmesa`` skip where libOSMesa cannot be used, with the reason
and the install command (``apt-get install libosmesa6``).  In CI (``CI=true``)
a skipped test is a failure: everything must run there.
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


_OSMESA_MISSING: list[str | None] = []  # [reason] once asked: None when OSMesa works here


def _osmesa_missing() -> str | None:
    """Why no OSMesa context can be made on this machine (None when one can): asked once per session."""
    if not _OSMESA_MISSING:
        try:
            shadelab.create_context(backend="osmesa").release()
            _OSMESA_MISSING.append(None)
        except shadelab.ContextUnavailable as exc:
            _OSMESA_MISSING.append(str(exc))
    return _OSMESA_MISSING[0]


def pytest_runtest_setup(item):
    # Tests marked `osmesa` need libOSMesa. Without it they skip, saying why and how to install it;
    # in CI a skip is a failure (below), so there they still have to run.
    if item.get_closest_marker("osmesa") is not None:
        reason = _osmesa_missing()
        if reason is not None:
            pytest.skip(f"needs libOSMesa, which cannot be used here; install it with "
                        f"`apt-get install libosmesa6` (shadelab said: {reason})")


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
