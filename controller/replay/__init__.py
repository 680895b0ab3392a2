"""The replay of the paper's Experiment 2 from a TOML scene.

Scenes, effects by stage, the membrane as the plant, the run and its summary.
"""
from membrane.exports import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "run_replay": "run", "write_outputs": "run", "trajectory": "timeline",
    "ReplayStopped": "run", "summarise": "summary",
    "summary_table": "summary", "load_scene": "scene", "parse_scene": "scene",
    "Scene": "scene", "scene_membrane": "scene", "scene_material": "scene",
    "EFFECTS": "effects",
})
