"""The quantitative study the paper did not do (``eyeinhand bench``).

Sections, measured side by side in one run:

- ``detection``, ``ibvs``, ``sim``, ``render``, ``slam``: the micro-benchmarks under ``bench/`` (each prints a JSON
  object as its last line);
- ``harvest``: full harvest trials over the paper's scene set and several seeds, in parallel, one
  roscore per trial, each recorded to a rosbag;
- ``viewpoints``: detection from the home view alone vs after the whole scan (from the harvest trials);
- ``displacement``: visual servo vs look-and-move when the fruit is pushed during the approach;
- ``speed``: cycle time, centring and overshoot at the stand-off against the approach speed.

:mod:`eyeinhand.bench.run` runs them, :mod:`eyeinhand.bench.report` writes ``report.md``, the plots
and ``bench.json``.
"""
