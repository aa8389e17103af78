from coursekeeper.cli import main


def test_help_lists_commands(capsys):
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


def test_top_level_exports_load_lazily_and_match_all():
    import subprocess
    import sys

    import coursekeeper

    assert sorted(coursekeeper.__all__) == sorted(list(coursekeeper._EXPORTS) + ["__version__"])
    for name in coursekeeper.__all__:
        assert getattr(coursekeeper, name) is not None
    from coursekeeper.engine import simulate
    assert coursekeeper.simulate is simulate
    # a bare import stays light: no engine, no matplotlib
    code = ("import sys, coursekeeper; "
            "print('coursekeeper.engine' in sys.modules, 'matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_top_level_help_lists_only_existing_actions():
    from coursekeeper.cli import build_parser

    text = build_parser().format_help()
    assert "kb check" not in text and "build, check" not in text
