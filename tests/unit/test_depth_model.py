"""Object distances in the semantic map: the depth source, the depth-model plug-in (with fakes), and
the map's text where no depth exists (one line saying so, not one per object)."""

from __future__ import annotations

import asyncio
import json

import numpy as np
import pytest

from profocus_graph.agents.graph_agent import GraphAgent
from profocus_graph.cli.options import context_settings
from profocus_graph.context import Context
from profocus_graph.envs.camera import ViewCamera
from profocus_graph.envs.views import ViewsWorld, stitcher, write_synthetic_views
from profocus_graph.errors import ConfigError
from profocus_graph.nodes._common import StepPerception
from profocus_graph.nodes.semantic_map import depth_estimator
from profocus_graph.perception import NO_DEPTH_LINE, DepthMapEstimator, MapEntry, NoDepth, semantic_map_lines
from profocus_graph.perception.depth import (
    DepthModel,
    ModelDepth,
    PerViewDepth,
    load_depth_model,
    run_depth_model,
)
from tests.fakes.depth import BrokenDepth, ColourDepth, ConstantDepth, colour_view_depth, encode_depth
from tests.fakes.fake_mattersim.worlds import scratch, synthetic

SIZE = (512, 256)
CAMERA = ViewCamera(320, 240)  # small views: quick to write and stitch


def entry(label: str, heading: float, depth: float | None) -> MapEntry:
    return MapEntry(label=label, heading=heading, depth=depth, box=(100, 100, 140, 160))


# ---- the map's text --------------------------------------------------------------------------------


def test_without_any_depth_the_map_says_so_once_and_the_lines_carry_no_distance():
    lines = semantic_map_lines([entry("sofa", -35, None), entry("lamp", 60, None)])
    assert lines == [
        NO_DEPTH_LINE,
        "turn left 35 degrees, sofa (bounding box [100, 100, 140, 160])",
        "turn right 60 degrees, lamp (bounding box [100, 100, 140, 160])",
    ]
    assert sum("unknown" in line for line in lines) == 1


def test_with_some_depth_only_the_objects_without_one_say_unknown():
    lines = semantic_map_lines([entry("sofa", -35, 2.44), entry("lamp", 60, None)], show_box=False)
    assert lines == ["turn left 35 degrees, sofa at 2.4 meters", "turn right 60 degrees, lamp at unknown distance"]


def test_a_line_that_repeats_an_earlier_one_word_for_word_is_written_once():
    # a text world's middle: and top: captions of a sector both name the stairs: two entries, one text
    level = MapEntry(label="stairs", heading=22.5, elevation=0.0, depth=None)
    above = MapEntry(label="stairs", heading=22.5, elevation=30.0, depth=None)
    sofa = MapEntry(label="sofa", heading=-40.0, elevation=0.0, depth=2.0)
    lines = semantic_map_lines([sofa, level, above], show_box=False)
    assert lines == ["turn left 40 degrees, sofa at 2.0 meters", "turn right 23 degrees, stairs at unknown distance"]


def test_an_empty_map_has_no_header():
    assert semantic_map_lines([]) == []


# ---- which depth a step uses ----------------------------------------------------------------------


def perception(*, env_depth: bool, panorama: bool = True) -> StepPerception:
    pano = np.zeros((SIZE[1], SIZE[0], 3), np.uint8) if panorama else None
    depth = np.full((SIZE[1], SIZE[0]), 5.0, np.float32) if env_depth else None
    return StepPerception(key=("v", 0.0, 0), observation=None, panorama=pano, depth=depth)


@pytest.mark.parametrize(
    "source, env_depth, model, expected",
    [
        ("auto", True, True, DepthMapEstimator),  # the environment's depth comes first
        ("auto", False, True, ModelDepth),
        ("auto", False, False, NoDepth),
        ("environment", False, True, NoDepth),
        ("model", True, True, ModelDepth),  # asked for: the model even where the world has depth
        ("none", True, True, NoDepth),
    ],
)
def test_the_depth_source_picks_the_estimator(source, env_depth, model, expected):
    ctx = Context(depth_source=source, depth_model=ConstantDepth(3.0) if model else None)
    est = depth_estimator(ctx, perception(env_depth=env_depth))
    assert type(est) is expected
    if expected is not NoDepth:
        assert est((10, 10, 30, 30), SIZE) == (5.0 if expected is DepthMapEstimator else 3.0)


def test_a_text_world_has_no_panorama_for_the_model():
    ctx = Context(depth_model=ConstantDepth(3.0))
    assert type(depth_estimator(ctx, perception(env_depth=False, panorama=False))) is NoDepth


def test_the_model_runs_once_a_step_and_only_when_a_box_needs_it():
    model = ConstantDepth(3.0)
    est = ModelDepth(model, np.zeros((SIZE[1], SIZE[0], 3), np.uint8))
    assert model.calls == 0
    assert [est((i, 0, i + 20, 20), SIZE) for i in range(0, 300, 50)] == [3.0] * 6
    assert model.calls == 1 and est.calls == 1


def test_a_depth_map_of_another_resolution_is_scaled_to_the_panorama():
    model = ConstantDepth(2.0, shape=(64, 128))
    assert ModelDepth(model, np.zeros((SIZE[1], SIZE[0], 3), np.uint8))((500, 10, 530, 40), SIZE) == 2.0


@pytest.mark.parametrize(
    "model, match",
    [
        (ConstantDepth(3.0, shape=(64, 100)), "fake-constant returned a 100×64 map; the panorama is 512×256"),
        (lambda p: np.zeros((4, 4, 3)), "returned float64 \\(4, 4, 3\\); a depth model returns a 2-D array"),
        (lambda p: "far", "returned <U3"),
        (BrokenDepth(), "fake-broken failed on a 512×256 panorama: CUDA out of memory"),
    ],
)
def test_a_bad_depth_model_is_named_with_what_went_wrong(model, match):
    with pytest.raises(ConfigError, match=match):
        run_depth_model(model, np.zeros((SIZE[1], SIZE[0], 3), np.uint8))


# ---- the plug-in: protocol, loading by name, settings ---------------------------------------------------


def test_a_spec_string_loads_the_model_once_building_a_class_with_no_arguments():
    first = load_depth_model("tests.fakes.depth:ConstantDepth3")
    assert isinstance(first, DepthModel) and first.metres == 3.0
    assert load_depth_model("tests.fakes.depth:ConstantDepth3") is first
    ctx = Context(depth_model="tests.fakes.depth:ConstantDepth3", depth_source="model")
    assert depth_estimator(ctx, perception(env_depth=True))((0, 0, 10, 10), SIZE) == 3.0


@pytest.mark.parametrize(
    "spec, match",
    [
        ("tests.fakes.depth", "expected 'package.module:attr'"),
        ("tests.fakes.nosuch:Model", "cannot be imported"),
        ("tests.fakes.depth:NoSuchModel", "cannot be imported"),
        ("tests.fakes.depth:METRES_PER_LEVEL", "is a float, not a callable depth model"),
    ],
)
def test_a_bad_spec_is_named(spec, match):
    with pytest.raises(ConfigError, match=match):
        load_depth_model(spec)


def test_context_validates_the_depth_settings():
    with pytest.raises(ConfigError, match="depth_source is 'model' but Context.depth_model is None"):
        Context(depth_source="model").validate()
    with pytest.raises(ConfigError, match="depth_model must be a depth model"):
        Context(depth_model=42).validate()
    with pytest.raises(ConfigError, match="depth_source must be one of"):
        Context(depth_source="sensor").validate()
    settings = Context(depth_model=ColourDepth()).settings()
    assert settings["depth_model"] == "fake-colour" and settings["depth_source"] == "auto"
    json.dumps(settings)  # results and recordings store them
    assert Context(depth_model=lambda p: p).settings()["depth_model"].endswith(":function")


def test_the_command_line_sets_a_depth_model_by_name():
    assert context_settings(["depth_model=tests.fakes.depth:ConstantDepth3", "depth_source=model"]) == {
        "depth_model": "tests.fakes.depth:ConstantDepth3",
        "depth_source": "model",
    }
    with pytest.raises(ConfigError, match="depth_source takes one of auto, environment, model, none"):
        context_settings(["depth_source=lidar"])


# ---- PerViewDepth: a perspective model as a panorama model ---------------------------------------------


def test_per_view_depth_of_a_constant_depth_scene_is_that_depth_everywhere_seen():
    # Every view of a sphere 4 m around the camera: z = 4 / ray scale; stitched back, 4 m per ray.
    pano = encode_depth(np.full((256, 512), 4.0))
    view_depth = colour_view_depth()
    depth = PerViewDepth(view_depth)(pano)

    valid = stitcher(512).valid
    assert view_depth.calls == 36 and depth.shape == (256, 512) and (depth[~valid] == 0).all()
    # Up to the 0.25 mm quantisation of z (times the ray scale) and OpenCV's rounding at cell edges.
    err = np.abs(depth[valid] - 4.0)
    assert np.percentile(err, 99.9) < 3e-4 and err.max() < 5e-3


def test_per_view_depth_recovers_the_bundled_worlds_depth():
    world = synthetic(1024)
    scan = world.scans[0]
    vp = world.house(scan).viewpoints[0]
    ray = world.panorama(scan, vp, 0.0)[1]
    coded = encode_depth(ray)  # what the fake "sees"
    model = PerViewDepth(batch=lambda views: [colour_view_depth()(v) for v in views], name="fake-batch")
    depth = run_depth_model(model, coded)

    valid = stitcher(1024).valid
    truth = coded[..., 0] * 0.04
    err = np.abs(depth - truth)[valid]
    # Exact up to the JPEG-free resampling of the colour views (linear) at depth edges.
    assert np.median(err) < 0.002 and np.percentile(err, 90) < 0.05
    ours = DepthMapEstimator(depth)
    diffs = [abs(ours(o.box, (1024, 512)) - o.distance) for o in world.scene_objects(scan, vp, 0.0)]
    assert np.mean(diffs) < 0.1


def test_per_view_depth_takes_ray_depth_too():
    # A model that returns distance along each ray (4 m everywhere) instead of z-depth.
    model = PerViewDepth(lambda rgb: np.full(rgb.shape[:2], 4.0), ray_depth=True, camera=CAMERA)
    depth = model(np.zeros((256, 512, 3), np.uint8))
    err = np.abs(depth[stitcher(512, CAMERA).valid] - 4.0)
    assert np.percentile(err, 99.9) < 3e-4 and err.max() < 5e-3


def test_per_view_depth_refuses_a_batch_of_the_wrong_length():
    with pytest.raises(ConfigError, match="returned 35 depth maps for 36 views"):
        PerViewDepth(batch=lambda views: views[:35], name="short")(np.zeros((64, 128, 3), np.uint8))
    with pytest.raises(ConfigError, match="exactly one of"):
        PerViewDepth()


# ---- through the graph, on real-image-path worlds --------------------------------------------------------


@pytest.fixture(scope="module")
def views_world():
    world = synthetic(1024)
    scan = world.scans[0]
    episode = world.episodes("synthetic", "val")[0]
    folder = scratch("graph-depth-views")
    for vp in {episode.start, *world.graph(scan).neighbors(episode.start)}:
        write_synthetic_views(world, scan, vp, folder, camera=CAMERA, depth=True)
    return world, folder, episode


def first_map(world_root, folder, episode, *, depth: bool, **context) -> list[str]:
    vw = ViewsWorld.from_folders(
        world_root, folder, view_size=CAMERA.size, panorama_width=1024, annotations=True, depth=depth
    )
    env = vw.env()
    env.reset(episode.task())
    agent = GraphAgent("profocus", context=Context(max_steps=1, **context))
    result = asyncio.run(agent.arun(episode.task(), env))
    return result.steps[0]["semantic_map"]


def test_views_with_depth_files_give_the_map_distances(views_world):
    world, folder, episode = views_world
    lines = first_map(world.root, folder, episode, depth=True)
    assert lines and NO_DEPTH_LINE not in lines
    assert all(" meters" in line for line in lines), lines


def test_views_without_depth_say_so_once(views_world):
    world, folder, episode = views_world
    lines = first_map(world.root, folder, episode, depth=False)
    assert lines[0] == NO_DEPTH_LINE and len(lines) > 1
    assert not any("meters" in line or "unknown distance" in line for line in lines[1:])
    assert first_map(world.root, folder, episode, depth=True, depth_source="none")[0] == NO_DEPTH_LINE


def test_a_plugged_in_model_gives_distances_where_the_views_have_no_depth(views_world):
    world, folder, episode = views_world
    model = ConstantDepth(3.0)
    lines = first_map(world.root, folder, episode, depth=False, depth_model=model)
    assert lines and all(line.endswith(" at 3.0 meters") for line in lines), lines
    assert model.calls >= 1
