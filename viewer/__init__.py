"""Offline playback, plots and run reports of locoman trajectories (the ``viz`` extra).

``viewer.page`` writes ``locoman show``'s self-contained HTML (meshcat), ``viewer.video``
its video (``show --out x.mp4|x.gif``: the page in headless Chromium, frame by frame),
``viewer.plot`` the ``locoman plot`` figure (matplotlib), ``viewer.report`` the
``locoman report`` directory. Trajectories come in through ``common.trajectory``; this
package imports no solver and no database code (the CLI in ``coordinator.cli.viz``
hands it rows).
"""
