"""The documents that describe the code are generated from it, or checked against it, so they cannot drift."""
from __future__ import annotations

import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_readme_topic_table_is_the_topic_table_of_the_code():
    from avrd_common.topics import markdown_table

    readme = (ROOT / "README.md").read_text()
    assert markdown_table() in readme, "README's topic table is stale: paste avrd_common.topics.markdown_table()"


def test_scenario_reference_lists_every_key_with_its_default():
    from avrd_bringup.cli.scenarios import reference_table

    doc = (ROOT / "docs" / "scenario-reference.md").read_text()
    assert doc.strip() == reference_table().strip(), (
        "docs/scenario-reference.md is stale: ./avrd scenarios --reference > docs/scenario-reference.md")


def test_paper_map_names_only_functions_that_exist():
    """docs/paper-map.md: every `module:function` it cites can be imported (the map cannot point at nothing)."""
    import importlib
    import re

    text = (ROOT / "docs" / "paper-map.md").read_text()
    refs = re.findall(r"`((?:avrd_\w+)(?:\.\w+)+):(\w+(?:\.\w+)?)`", text)
    assert len(refs) > 40, "the paper map should cover the report's subroutines and equations"
    missing = []
    for module, name in refs:
        try:
            obj = importlib.import_module(module)
            for part in name.split("."):
                obj = getattr(obj, part)
        except (ImportError, AttributeError):
            missing.append(f"{module}:{name}")
    assert not missing, f"docs/paper-map.md names what does not exist: {missing}"
