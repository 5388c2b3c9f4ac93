"""`uav-hunt console`: errors a user can cause end with one line and exit code 2."""

from mission.cli import main


def test_unknown_scenario_is_one_line_exit_2(capsys):
    assert main(["console", "no_such_scenario"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("uav-hunt: error:") and "no_such_scenario" in err[0]


def test_connect_needs_external(capsys):
    assert main(["console", "fig5", "--inprocess", "--connect", "udpin://0.0.0.0:14540"]) == 2
    assert capsys.readouterr().err.strip() == "uav-hunt: error: --connect goes with --external"


def test_help_names_the_console_options(capsys):
    try:
        main(["console", "--help"])
    except SystemExit as e:
        assert e.code == 0
    out = capsys.readouterr().out
    for option in ("--inprocess", "--external", "--speed", "--strategy", "--control", "--out"):
        assert option in out
