"""``saml`` commands that need an extra the install lacks say which, and exit 2."""

import argparse

import pytest

from model.cli import run


def _parser_raising(exc: BaseException) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="saml")
    sub = parser.add_subparsers(dest="command", required=True)

    def fail(_args):
        raise exc

    sub.add_parser("data").set_defaults(func=fail)
    return parser


def test_a_missing_train_package_names_the_extra(capsys):
    assert run(_parser_raising(ModuleNotFoundError("No module named 'lxml'", name="lxml")), ["data"]) == 2
    err = capsys.readouterr().err
    assert "saml data: error: this command needs lxml, in the [train] extra" in err
    assert "pip install 'saml[train]'" in err


def test_any_other_missing_module_is_not_hidden():
    with pytest.raises(ModuleNotFoundError):
        run(_parser_raising(ModuleNotFoundError("No module named 'foo'", name="foo")), ["data"])
