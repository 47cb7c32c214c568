"""The dashboard: a live, read-only web page over a search database, and the comparison
of two runs (``locoman dashboard``, ``locoman compare``).

``data`` builds the page's typed views from the store's read side (``store.reads``,
``store.dashboard_reads``), ``compare`` the side-by-side view of two runs (what
``locoman compare`` prints), ``jsonable`` makes them strict JSON, ``server`` serves them
(Starlette and uvicorn, the ``viz`` extra), ``static/`` holds the page, its script and
its style (no outside resource).
"""
