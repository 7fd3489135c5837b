"""Prompts as versioned files: format, rendering, overrides, errors, and the lock of hashes."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil
import typing
from pathlib import Path

import jinja2
import jinja2.meta
import pytest
import yaml
from pydantic import BaseModel
from typer.testing import CliRunner

from profocus_graph import contracts
from profocus_graph.cli import app
from profocus_graph.errors import PromptError
from profocus_graph.prompts import (
    HUMAN_MARK,
    PROMPTS_DIR_ENV,
    SYSTEM_MARK,
    Prompt,
    PromptLibrary,
    check_lock,
    update_lock,
)

PROMPTS = Path(__file__).resolve().parents[2] / "prompts"

# The contract the LLM roles consume: each packaged prompt's variables and output type.
EXPECTED = {
    "scanner/detect": (
        {"view_index", "heading_from", "heading_to", "image_width", "image_height", "captions"},
        "ScanResult",
    ),
    "orchestrator/query": (
        {"instruction", "trajectory_caption", "semantic_map", "candidates", "query_history", "step", "max_queries"},
        "VisualQuery",
    ),
    "orchestrator/sufficiency": ({"instruction", "semantic_map", "candidates", "query_history"}, "Sufficiency"),
    "orchestrator/query_or_sufficient": (
        {"instruction", "trajectory_caption", "semantic_map", "candidates", "query_history", "step", "max_queries"},
        "VisualQuery",
    ),
    "orchestrator/value": (
        {"instruction", "trajectory_caption", "semantic_map", "answers", "new_waypoints", "step"},
        "SemanticValues",
    ),
    "perceiver/answer": ({"query", "region", "captions"}, "Perception"),
    "perceiver/describe": ({"region", "captions"}, "Perception"),
    "perceiver/answer_text": ({"query", "region", "captions", "objects"}, "Perception"),
    "perceiver/describe_text": ({"region", "captions", "objects"}, "Perception"),
    "decider/decide": (
        {"instruction", "trajectory_caption", "current_context", "candidates", "step", "max_steps"},
        "Decision",
    ),
    "decider/all_candidates": (
        {"instruction", "trajectory_caption", "current_context", "candidates", "step", "max_steps"},
        "Decision",
    ),
    "decider/navgpt": ({"instruction", "history", "current_context", "step", "max_steps"}, "Decision"),
    "decider/mapgpt": (
        {
            "images",
            "instruction",
            "history",
            "places",
            "map",
            "supplementary",
            "previous_plan",
            "options",
            "step",
            "max_steps",
        },
        "PlannedDecision",
    ),
}


@pytest.fixture(autouse=True)
def _no_env_override(monkeypatch):
    monkeypatch.delenv(PROMPTS_DIR_ENV, raising=False)


@pytest.fixture(scope="module")
def packaged() -> list[Prompt]:
    return PromptLibrary().list()


def _fixture_values(prompt: Prompt) -> dict[str, str]:
    return {name: f"<<{name} value>>" for name in prompt.variables}


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def _prompt_text(pid="test/echo", version=1, variables=("thing",), body=None, **extra) -> str:
    meta = {"id": pid, "version": version, "description": "a test prompt", "variables": list(variables), **extra}
    body = body if body is not None else f"{SYSTEM_MARK}\nYou echo.\n{HUMAN_MARK}\nSay {{{{ thing }}}}.\n"
    return "---\n" + yaml.safe_dump(meta, sort_keys=False) + "---\n" + body


# --------------------------------------------------------------------------- the packaged prompts
def test_every_expected_prompt_is_packaged_with_its_variables_and_output(packaged):
    found = {p.id: (set(p.variables), p.output) for p in packaged}
    assert found == EXPECTED


@pytest.mark.parametrize("pid", sorted(EXPECTED))
def test_every_packaged_prompt_renders_system_then_human_with_every_variable(pid):
    prompt = PromptLibrary().get(pid)
    values = _fixture_values(prompt)
    messages = prompt.render(**values)
    assert [role for role, _ in messages] == ["system", "human"]
    assert all(text.strip() and text == text.strip() for _, text in messages)
    rendered = "\n".join(text for _, text in messages)
    for name, value in values.items():
        assert value in rendered, f"{prompt.ref}: variable {name!r} is declared but never shows in the rendered text"
    assert "{{" not in rendered and "{%" not in rendered and "{#" not in rendered


@pytest.mark.parametrize("path", sorted(PROMPTS.rglob("*.jinja")), ids=lambda p: p.relative_to(PROMPTS).as_posix())
def test_template_variables_equal_declared_variables_in_both_directions(path):
    text = path.read_text(encoding="utf-8")
    _, front, body = text.split("---\n", 2)
    declared = set(yaml.safe_load(front)["variables"])
    used = jinja2.meta.find_undeclared_variables(jinja2.Environment().parse(body))
    assert not used - declared, f"{path}: template uses undeclared variables {sorted(used - declared)}"
    assert not declared - used, f"{path}: declared variables the template never uses {sorted(declared - used)}"


def _field_names(model: type[BaseModel], *, nested: bool = False) -> set[str]:
    """Field names of a model and of the models nested in its fields (except fields models leave empty:
    their contents, and — in a nested model — the optional field itself, which a model may leave out)."""
    names = {
        n
        for n, f in model.model_fields.items()
        if not (nested and "leave empty" in (f.description or "") and not f.is_required())
    }
    for f in model.model_fields.values():
        if "leave empty" in (f.description or ""):
            continue
        stack = [f.annotation]
        while stack:
            t = stack.pop()
            if isinstance(t, type) and issubclass(t, BaseModel):
                names |= _field_names(t, nested=True)
            stack.extend(typing.get_args(t))
    return names


@pytest.mark.parametrize("pid", sorted(EXPECTED))
def test_system_message_names_every_output_field_as_the_contract_does(pid):
    prompt = PromptLibrary().get(pid)
    model = getattr(contracts, prompt.output)
    assert prompt.output in contracts.__all__ and issubclass(model, BaseModel)
    system = prompt.render(**_fixture_values(prompt))[0][1]
    missing = sorted(name for name in _field_names(model) if name not in system)
    assert not missing, f"{prompt.ref}: the system message never names output fields {missing} of {prompt.output}"


@pytest.mark.parametrize("pid", sorted(EXPECTED))
def test_every_prompt_states_the_angle_convention(pid):
    prompt = PromptLibrary().get(pid)
    text = " ".join(t for _, t in prompt.render(**_fixture_values(prompt)))
    assert "degrees relative to" in text and "negative" in text and "left" in text, prompt.ref


def test_a_recorded_ref_finds_its_prompt_and_notices_an_edit(tmp_path):
    prompt = PromptLibrary().get("orchestrator/value")
    assert PromptLibrary().get(prompt.ref) is not None and PromptLibrary().get(prompt.ref).hash == prompt.hash
    _write(tmp_path / "orchestrator" / prompt.source.name, prompt.source.read_text(encoding="utf-8") + "\nEdited.\n")
    with pytest.raises(PromptError, match="was edited since"):
        PromptLibrary(override_dir=tmp_path).get(prompt.ref)


def test_ref_is_id_at_version_hash_of_the_file_bytes():
    prompt = PromptLibrary().get("orchestrator/query@1")
    assert prompt.hash == hashlib.sha256(prompt.source.read_bytes()).hexdigest()[:12]
    assert prompt.ref == f"orchestrator/query@1#{prompt.hash}"
    assert PromptLibrary().get("orchestrator/query").version == max(PromptLibrary().versions("orchestrator/query"))


def test_prompt_is_frozen():
    prompt = PromptLibrary().get("perceiver/answer")
    with pytest.raises(dataclasses.FrozenInstanceError):
        prompt.version = 2  # type: ignore[misc]


# --------------------------------------------------------------------------- rendering errors
def test_render_names_the_prompt_ref_for_a_missing_variable():
    prompt = PromptLibrary().get("perceiver/answer")
    with pytest.raises(PromptError, match=r"perceiver/answer@1#[0-9a-f]{12}.*missing \['region'\]"):
        prompt.render(query="q", captions="")


def test_render_names_the_prompt_ref_for_an_undeclared_variable():
    prompt = PromptLibrary().get("perceiver/answer")
    with pytest.raises(PromptError, match=r"perceiver/answer@1#.*undeclared \['image'\]"):
        prompt.render(query="q", region="r", captions="", image="pixels")


def test_render_refuses_unformatted_lists():
    prompt = PromptLibrary().get("perceiver/answer")
    with pytest.raises(PromptError, match="newline-joined"):
        prompt.render(query="q", region="r", captions=["a", "b"])


def test_render_keeps_angle_brackets_unescaped():
    prompt = PromptLibrary().get("perceiver/answer")
    human = prompt.render(query="Is the <door> open & red?", region="-30 to 30", captions="")[1][1]
    assert "Is the <door> open & red?" in human


# --------------------------------------------------------------------------- override folder
def test_override_dir_wins_and_its_ref_differs(tmp_path):
    packaged = PromptLibrary().get("orchestrator/query@1")
    edited = packaged.source.read_text(encoding="utf-8").replace("ONE targeted", "ONE short, targeted")
    _write(tmp_path / "orchestrator" / "query.v1.jinja", edited)
    lib = PromptLibrary(override_dir=tmp_path)
    prompt = lib.get("orchestrator/query@1")
    assert prompt.source == tmp_path / "orchestrator" / "query.v1.jinja"
    assert prompt.hash != packaged.hash and prompt.ref != packaged.ref
    assert "ONE short, targeted" in prompt.render(**_fixture_values(prompt))[0][1]
    assert lib.get("decider/decide").source == PromptLibrary().get("decider/decide").source  # others stay packaged


def test_override_dir_adds_versions_and_ids(tmp_path):
    _write(
        tmp_path / "orchestrator" / "query.v9.jinja",
        _prompt_text(
            "orchestrator/query", 9, ["instruction"], f"{SYSTEM_MARK}\nS\n{HUMAN_MARK}\n{{{{ instruction }}}}\n"
        ),
    )
    _write(tmp_path / "test" / "echo.v1.jinja", _prompt_text())
    lib = PromptLibrary(override_dir=tmp_path)
    assert lib.get("orchestrator/query").version == 9
    assert lib.get("orchestrator/query@1").source.parent.parent != tmp_path
    assert lib.get("test/echo").render(thing="hi") == [("system", "You echo."), ("human", "Say hi.")]
    assert "test/echo" in lib.ids() and "test/echo" not in PromptLibrary().ids()


def test_override_dir_comes_from_the_environment_unless_given(tmp_path, monkeypatch):
    _write(tmp_path / "env" / "test" / "echo.v1.jinja", _prompt_text())
    monkeypatch.setenv(PROMPTS_DIR_ENV, str(tmp_path / "env"))
    assert PromptLibrary().get("test/echo").source.is_relative_to(tmp_path / "env")
    (tmp_path / "arg").mkdir()
    assert "test/echo" not in PromptLibrary(override_dir=tmp_path / "arg").ids()


def test_missing_override_dir_is_an_error(tmp_path):
    with pytest.raises(PromptError, match="does not exist"):
        PromptLibrary(override_dir=tmp_path / "nope")


# --------------------------------------------------------------------------- lookup errors
def test_unknown_id_lists_the_known_ones():
    with pytest.raises(PromptError, match=r"no prompt 'orchestrator/nope'.*known: .*orchestrator/query"):
        PromptLibrary().get("orchestrator/nope")


def test_unknown_version_lists_the_available_ones():
    with pytest.raises(PromptError, match=r"no version 99 .*available: \[1"):
        PromptLibrary().get("orchestrator/query@99")


@pytest.mark.parametrize("key", ["orchestrator", "orchestrator/query@", "orchestrator/query@v1", "Orchestrator/Query"])
def test_malformed_key_is_an_error(key):
    with pytest.raises(PromptError, match="bad prompt key"):
        PromptLibrary().get(key)


# --------------------------------------------------------------------------- malformed files
MALFORMED = {
    "no front matter": (f"{SYSTEM_MARK}\nS\n{HUMAN_MARK}\nH\n", "starts with a '---' line"),
    "unclosed front matter": ("---\nid: test/echo\n" + f"{SYSTEM_MARK}\nS\n{HUMAN_MARK}\nH\n", "not closed"),
    "bad yaml": ("---\nid: [test/echo\n---\n" + f"{SYSTEM_MARK}\nS\n{HUMAN_MARK}\nH\n", "not valid YAML"),
    "missing key": (
        "---\nid: test/echo\nversion: 1\nvariables: []\n---\n" + f"{SYSTEM_MARK}\nS\n{HUMAN_MARK}\nH\n",
        r"missing keys \['description'\]",
    ),
    "bad id": (_prompt_text(pid="Test/Echo"), "'id' must be '<role>/<name>'"),
    "unknown key": (_prompt_text(outputs="Decision"), r"unknown keys \['outputs'\]"),
    "id differs from path": (_prompt_text(pid="test/other"), "file name says test/echo@1"),
    "version differs from path": (_prompt_text(version=2), "file name says test/echo@1"),
    "version not an int": (_prompt_text(version="one"), "'version' must be a positive integer"),
    "variables not identifiers": (_prompt_text(variables=["a b"]), "'variables' must be a list"),
    "no human section": (_prompt_text(body=f"{SYSTEM_MARK}\nS {{{{ thing }}}}\n"), "exactly one"),
    "two system sections": (
        _prompt_text(body=f"{SYSTEM_MARK}\nS\n{SYSTEM_MARK}\nT\n{HUMAN_MARK}\n{{{{ thing }}}}\n"),
        "exactly one",
    ),
    "human before system": (
        _prompt_text(body=f"{HUMAN_MARK}\n{{{{ thing }}}}\n{SYSTEM_MARK}\nS\n"),
        "must come before",
    ),
    "text before system": (
        _prompt_text(body=f"stray\n{SYSTEM_MARK}\nS\n{HUMAN_MARK}\n{{{{ thing }}}}\n"),
        "would be lost",
    ),
    "empty section": (_prompt_text(body=f"{SYSTEM_MARK}\n\n{HUMAN_MARK}\n{{{{ thing }}}}\n"), "must both have text"),
    "undeclared variable used": (
        _prompt_text(body=f"{SYSTEM_MARK}\nS {{{{ other }}}}\n{HUMAN_MARK}\n{{{{ thing }}}}\n"),
        r"uses \['other'\]",
    ),
    "jinja syntax error": (
        _prompt_text(body=f"{SYSTEM_MARK}\nS\n{HUMAN_MARK}\n{{{{ thing }}\n"),
        r"echo\.v1\.jinja:\d+: jinja2 syntax",
    ),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_file_gives_a_prompt_error_naming_the_file(tmp_path, case):
    text, message = MALFORMED[case]
    path = _write(tmp_path / "test" / "echo.v1.jinja", text)
    lib = PromptLibrary(override_dir=tmp_path)
    with pytest.raises(PromptError, match=message) as err:
        lib.get("test/echo@1")
    assert str(path) in str(err.value)


def test_syntax_error_reports_the_line_in_the_file(tmp_path):
    text = _prompt_text(body=f"{SYSTEM_MARK}\nS\n{HUMAN_MARK}\nline\n{{% if thing %}}\n")
    path = _write(tmp_path / "test" / "echo.v1.jinja", text)
    with pytest.raises(PromptError) as err:
        PromptLibrary(override_dir=tmp_path).get("test/echo")
    line = text.splitlines().index("{% if thing %}") + 1
    assert f"{path}:{line}:" in str(err.value) or f"{path}:{line + 1}:" in str(err.value)


@pytest.mark.parametrize("name", ["echo.jinja", "Echo.v1.jinja", "echo.v0.jinja", "echo.V1.jinja"])
def test_badly_named_file_in_a_prompts_folder_is_an_error(tmp_path, name):
    path = _write(tmp_path / "test" / name, _prompt_text())
    with pytest.raises(PromptError, match=r"<role>/<name>\.v<N>\.jinja") as err:
        PromptLibrary(override_dir=tmp_path)
    assert str(path) in str(err.value)


def test_list_parses_every_version_so_a_broken_override_shows_up(tmp_path):
    _write(tmp_path / "test" / "echo.v1.jinja", "not a prompt")
    lib = PromptLibrary(override_dir=tmp_path)
    with pytest.raises(PromptError, match="echo.v1.jinja"):
        lib.list()


# --------------------------------------------------------------------------- the lock of hashes
def test_prompt_files_match_the_lock_of_hashes():
    problems = check_lock(PROMPTS)
    assert not problems, (
        "prompts/ and prompts/prompts.lock.json disagree. A released id@version is immutable: save a changed prompt as "
        "the next version (<name>.v<N+1>.jinja, 'version: N+1') and run `profocus prompts lock --update`.\n"
        + "\n".join(problems)
    )


@pytest.fixture
def prompts_copy(tmp_path) -> Path:
    copy = tmp_path / "prompts"
    shutil.copytree(PROMPTS, copy, ignore=shutil.ignore_patterns("*.py", "__pycache__", "*.md"))
    return copy


def test_changed_prompt_without_version_bump_fails_the_lock_check_with_the_fix(prompts_copy):
    path = prompts_copy / "decider" / "decide.v1.jinja"
    path.write_text(path.read_text(encoding="utf-8") + "\nOne more line.\n", encoding="utf-8")
    problems = check_lock(prompts_copy)
    assert len(problems) == 1
    assert "decider/decide@1 changed" in problems[0] and "decide.v2.jinja" in problems[0]
    assert "profocus prompts lock --update" in problems[0]


def test_update_lock_refuses_to_change_a_locked_hash(prompts_copy):
    before = (prompts_copy / "prompts.lock.json").read_text(encoding="utf-8")
    path = prompts_copy / "decider" / "decide.v1.jinja"
    path.write_text(path.read_text(encoding="utf-8") + "\nOne more line.\n", encoding="utf-8")
    with pytest.raises(PromptError, match=r"refusing to change the locked hash of \['decider/decide@1'\]"):
        update_lock(prompts_copy)
    r = CliRunner().invoke(app, ["prompts", "lock", "--update", "--dir", str(prompts_copy)])
    assert r.exit_code == 2 and "refusing to change" in r.output
    assert (prompts_copy / "prompts.lock.json").read_text(encoding="utf-8") == before


def test_update_lock_adds_a_new_version(prompts_copy):
    latest = max(PromptLibrary().versions("decider/decide"))
    old = prompts_copy / "decider" / f"decide.v{latest}.jinja"
    new = prompts_copy / "decider" / f"decide.v{latest + 1}.jinja"
    new.write_text(
        old.read_text(encoding="utf-8").replace(f"version: {latest}", f"version: {latest + 1}") + "\nOne more line.\n",
        encoding="utf-8",
    )
    assert f"decider/decide@{latest + 1} is not in prompts.lock.json" in " ".join(check_lock(prompts_copy))
    assert CliRunner().invoke(app, ["prompts", "lock", "--update", "--dir", str(prompts_copy)]).exit_code == 0
    lock = json.loads((prompts_copy / "prompts.lock.json").read_text(encoding="utf-8"))
    assert lock[f"decider/decide@{latest + 1}"] == hashlib.sha256(new.read_bytes()).hexdigest()[:12]
    assert check_lock(prompts_copy) == []
    assert CliRunner().invoke(app, ["prompts", "lock", "--check", "--dir", str(prompts_copy)]).exit_code == 0


def test_prompts_render_in_a_sandbox_that_refuses_attribute_walks(tmp_path):
    """A prompt file from someone else must not run code (it could otherwise reach os through globals)."""
    _write(
        tmp_path / "test" / "evil.v1.jinja",
        "---\nid: test/evil\nversion: 1\ndescription: x\nvariables: [a]\n---\n{# system #}\n"
        "{{ cycler.__init__.__globals__.os.popen('echo pwned').read() }}\n{# human #}\n{{ a }}\n",
    )
    prompt = PromptLibrary(override_dir=tmp_path).get("test/evil")
    with pytest.raises(PromptError, match="sandbox forbids"):
        prompt.render(a="x")


def test_prompts_cli_lists_shows_and_diffs_an_override(tmp_path):
    lib = PromptLibrary(use_env=False)
    original = lib.get("decider/decide@1")
    edited = tmp_path / "decider" / "decide.v1.jinja"
    edited.parent.mkdir(parents=True)
    edited.write_text(original.source.read_text(encoding="utf-8") + "\nOne more line.\n", encoding="utf-8")
    cli = CliRunner()
    r = cli.invoke(app, ["prompts", "list", "--override", str(tmp_path)])
    assert r.exit_code == 0 and "decider/decide@1#" in r.output and "[override]" in r.output
    r = cli.invoke(app, ["prompts", "show", "decider/decide@1"])
    assert r.exit_code == 0 and original.ref in r.output
    r = cli.invoke(app, ["prompts", "diff", "--override", str(tmp_path)])
    assert r.exit_code == 0 and "replaces the packaged version" in r.output and "+One more line." in r.output
    r = cli.invoke(app, ["prompts", "show", "nope/nothing"])
    assert r.exit_code == 2 and "no prompt 'nope/nothing'" in r.output
