"""A spec derived into a sub-folder of another's (generated/bluerov2 inside generated/): deriving the
outer spec keeps it, and the outer freshness check leaves it to its own check."""
import json

from derivations import derive
from derivations.freshness import nested_derivations, stale_files
from derivations.report import GENERATOR

# a manifest that is derive's own (derive replaces only a folder whose spec.json carries its marker)
MANIFEST = json.dumps({"generator": GENERATOR})


def _tree(folder):
    return {p.relative_to(folder).as_posix(): p.read_text() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_freshness_leaves_a_nested_derivation_to_its_own_check(tmp_path):
    fresh, committed = tmp_path / "fresh", tmp_path / "committed"
    for folder in (fresh, committed):
        (folder / "c").mkdir(parents=True)
        (folder / "spec.json").write_text("{}")
        (folder / "c" / "a.c").write_text("int a;")
    (committed / "inner" / "c").mkdir(parents=True)
    (committed / "inner" / "spec.json").write_text("{}")
    (committed / "inner" / "c" / "b.c").write_text("int b;")
    assert nested_derivations(committed) == [committed / "inner"]
    assert stale_files(committed, fresh) == []
    # a stray file that is not in a derivation of its own is still reported
    (committed / "stray").mkdir()
    (committed / "stray" / "x.txt").write_text("x")
    assert stale_files(committed, fresh) == [("stray/x.txt", "no longer generated")]


def test_derive_keeps_a_nested_derivation(tmp_path, monkeypatch):
    out = tmp_path / "generated"
    monkeypatch.setattr(derive, "artifacts", lambda spec, progress=None: {"spec.json": MANIFEST,
                                                                          "c/a.c": "int a;"})
    derive.write("outer.py", out)
    (out / "inner" / "c").mkdir(parents=True)
    (out / "inner" / "spec.json").write_text('{"inner": 1}')
    (out / "inner" / "c" / "b.c").write_text("int b;")
    (out / "old-only.txt").write_text("gone")
    monkeypatch.setattr(derive, "artifacts", lambda spec, progress=None: {"spec.json": MANIFEST,
                                                                          "c/a.c": "int a2;"})
    derive.write("outer.py", out)
    assert _tree(out) == {"spec.json": MANIFEST, "c/a.c": "int a2;", "inner/spec.json": '{"inner": 1}',
                          "inner/c/b.c": "int b;"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["generated"]     # no temporary folder left
