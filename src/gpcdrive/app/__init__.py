"""The browser designer ``gpcdrive app``: a client of the library like the CLI.

:mod:`~gpcdrive.app.server` (Starlette routes, :func:`~gpcdrive.app.server.serve`),
:mod:`~gpcdrive.app.compute` (what the API computes), :mod:`~gpcdrive.app.schema` (the one
adapter to the configuration schema), :mod:`~gpcdrive.app.tuning` ("tune from here" jobs),
:mod:`~gpcdrive.app.harness` (start the app and headless Chromium for tests and benchmarks);
the page and its assets are package data in ``static/``. See ``docs/app.md``.
"""
