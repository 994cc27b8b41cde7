"""The generated scene reference in docs/ matches the schema."""

from pathlib import Path

from geosim.scene.reference import markdown


def test_scene_reference_is_current():
    page = Path(__file__).resolve().parents[2] / "docs" / "scenes.md"
    assert page.read_text() == markdown(), "run: python -m geosim.scene.reference > docs/scenes.md"
