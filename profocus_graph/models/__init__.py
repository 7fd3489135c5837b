"""Real model backends: configuration per role, images, structured output, cache, usage and cost.

The one place that knows providers (:func:`load_chat_model`). Everything else sees LangChain
chat models and :class:`~profocus_graph.roles.base.CallRecord` s.
"""

from __future__ import annotations

import importlib
from typing import Any

# name → submodule, imported on first use: the CLI and the config layer must not pay for langchain
_EXPORTS = {
    "ResponseCache": "cache",
    "cache_key": "cache",
    "MODEL_ROLES": "config",
    "PRESETS": "config",
    "CacheSpec": "config",
    "ModelsConfig": "config",
    "ModelSpec": "config",
    "Price": "config",
    "StructuredMethod": "config",
    "apply_overrides": "config",
    "load_chat_model": "config",
    "load_models_config": "config",
    "require_api_key": "config",
    "resolve_models": "config",
    "LocalServer": "local",
    "EncodedImage": "images",
    "encode_image": "images",
    "image_blocks": "images",
    "remember_secret": "secrets",
    "scrub": "secrets",
    "StructuredCaller": "structured",
    "is_retryable": "structured",
    "method_refused": "structured",
    "negotiated_methods": "structured",
    "parse_reply": "structured",
    "Usage": "usage",
    "call_cost": "usage",
    "summarize": "usage",
    "usage_of": "usage",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'profocus_graph.models' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"profocus_graph.models.{module}"), name)
    globals()[name] = value
    return value
