"""Reproductions of the papers: each module has ``run(out_dir, quick=False, progress=None)``
that writes ``report.md``, figures and ``results.json`` into ``out_dir`` and returns the
results; ``progress(line)``, if given, is called with one line as each stage starts."""
