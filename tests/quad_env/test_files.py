"""Writing a set of files: all temporaries first, the marker renamed last, nothing half done."""

import pytest

from quad_env.files import WriteError, replace_all_via


def writer(text):
    return lambda tmp: tmp.write_text(text)


def test_a_set_is_renamed_marker_last_and_a_failed_write_touches_none_of_it(tmp_path,
                                                                              monkeypatch):
    model, stats = tmp_path / "model", tmp_path / "stats"
    replace_all_via([(model, writer("m1"), None), (stats, writer("s1"), None)])
    assert (model.read_text(), stats.read_text()) == ("m1", "s1")

    def fail(tmp):
        tmp.write_text("half")
        raise OSError(28, "No space left on device")

    with pytest.raises(WriteError, match=f"could not write {stats}: No space left"):
        replace_all_via([(model, writer("m2"), None), (stats, fail, None)])
    assert (model.read_text(), stats.read_text()) == ("m1", "s1")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model", "stats"]

    order = []
    real = type(model).replace
    monkeypatch.setattr(type(model), "replace", lambda self, t: (order.append(t.name),
                                                                  real(self, t))[1])
    replace_all_via([(model, writer("m3"), None), (stats, writer("s3"), None)])
    assert order == ["stats", "model"]
    assert (model.read_text(), stats.read_text()) == ("m3", "s3")
