"""What a failed model call means: a bad moment, an endpoint that is down, or a method it refuses.

:class:`~profocus_graph.models.structured.StructuredCaller` asks these questions of every exception a
chat model raises: :func:`is_retryable` (rate limits, timeouts, 5xx, dropped connections: retried with
backoff), :func:`endpoint_fault` (a refused connection, an unknown host, a refused key, an unknown model:
never retried, the run stops), :func:`method_refused` (the endpoint rejects the structured-output method:
switch once to the next), :func:`is_fatal` (a bug or a request no retry can fix). :func:`endpoint_error`
writes the one paragraph a user reads — role/call, ``provider:model``, base URL, the error and the fix —
with every provider text scrubbed of keys.
"""

from __future__ import annotations

import asyncio
import re
import socket
from collections.abc import Sequence

from profocus_graph.contracts import CallRecord
from profocus_graph.errors import EndpointError
from profocus_graph.models.config import ModelSpec
from profocus_graph.models.secrets import scrub

__all__ = [
    "is_retryable",
    "endpoint_fault",
    "method_refused",
    "is_fatal",
    "endpoint_error",
    "endpoint_fix",
    "brief",
    "error_chain",
]

# What an error about the request's structured-output shape names (llama-cpp-python answers a
# json_schema response_format with HTTP 500 and a pydantic error naming `response_format`).
_STRUCTURED_TERMS = re.compile(
    r"response_format|json_schema|json_object|guided_json|tool_choice|\btools?\b|function[ _]call", re.IGNORECASE
)


# --------------------------------------------------------------------------- errors
def _status(exc: BaseException) -> int | None:
    code = getattr(exc, "status_code", None)
    if code is None:
        code = getattr(getattr(exc, "response", None), "status_code", None)
    return code if isinstance(code, int) else None


def error_chain(exc: BaseException) -> list[BaseException]:
    """The exception and its causes (``__cause__``, else ``__context__``), outermost first."""
    out: list[BaseException] = []
    cur: BaseException | None = exc
    while cur is not None and len(out) < 16 and cur not in out:
        out.append(cur)
        cur = cur.__cause__ or cur.__context__
    return out


def endpoint_fault(exc: BaseException) -> str | None:
    """What is wrong with the endpoint itself, when no retry can help: ``unreachable`` (connection
    refused), ``dns`` (the host name does not resolve), ``auth`` (401/403: key refused) or ``model``
    (404: the server does not serve the model, or the URL path is wrong). None for anything else."""
    for e in error_chain(exc):
        if isinstance(e, socket.gaierror):
            return "dns"
        if isinstance(e, ConnectionRefusedError):
            return "unreachable"
    code = _status(exc)
    if code in (401, 403):
        return "auth"
    if code == 404:
        return "model"
    return None


def is_retryable(exc: BaseException) -> bool:
    """Rate limits, timeouts, 5xx and connection errors (provider-neutral where possible) — but never a
    refused connection, an unknown host, a refused key or an unknown model (:func:`endpoint_fault`),
    nor a refused structured method (a 5xx naming ``response_format``: :func:`method_refused`)."""
    if endpoint_fault(exc) is not None or method_refused(exc, proven=True):
        return False
    flag = getattr(exc, "is_retryable", None)  # langchain-core 1.9 ModelError subclasses
    if isinstance(flag, bool):
        return flag
    if isinstance(exc, (asyncio.TimeoutError, TimeoutError, ConnectionError)):
        return True
    code = _status(exc)
    if code is not None:
        return code in (408, 409, 429) or code >= 500
    name = type(exc).__name__
    return any(s in name for s in ("Timeout", "Connection", "RateLimit", "InternalServer", "ServiceUnavailable"))


def is_fatal(exc: BaseException) -> bool:
    """Errors a run must stop on even when a fallback exists (bad key, unknown model, a request the
    provider refuses, a bug). Exhausted transient errors, refusals and context overflow fall back."""
    from langchain_core.exceptions import ContextOverflowError, ModelRefusalError

    return not (is_retryable(exc) or isinstance(exc, (ContextOverflowError, ModelRefusalError)))


def method_refused(exc: BaseException, *, proven: bool = False) -> bool:
    """The endpoint refused the request's structured-output shape, so another method may work.

    True for a method the integration does not offer (``NotImplementedError``) and for an HTTP 4xx/5xx
    whose message names the shape (``response_format``, ``json_schema``, ``tools``, ``tool_choice``, …).
    A bare 400/422 counts too unless the method is ``proven`` (it has worked at this endpoint: the
    400 is then about this request — its length, say — not the method). Never a refused key, an
    unknown model, a rate limit, a timeout, a context overflow or a model's refusal to answer.
    """
    if isinstance(exc, NotImplementedError):
        return True
    from langchain_core.exceptions import ContextOverflowError, ModelRefusalError

    if isinstance(exc, (ContextOverflowError, ModelRefusalError)) or endpoint_fault(exc) is not None:
        return False
    code = _status(exc)
    if code in (408, 409, 429):
        return False
    if code is not None and code >= 400 and _STRUCTURED_TERMS.search(str(exc)):
        return True
    bad_request = code in (400, 422) or type(exc).__name__ in ("ModelInvalidRequestError", "BadRequestError")
    return bad_request and not proven


def brief(exc: BaseException) -> str:
    """One line naming the error and the provider's message, secrets scrubbed."""
    text = str(exc).replace("\n", " ")
    root = error_chain(exc)[-1]
    if root is not exc and str(root) and str(root) not in text:  # e.g. "Connect call failed ('127.0.0.1', 9)"
        text += f" ({str(root).strip()})"
    return scrub(f"{type(exc).__name__}: {text[:300]}")


_WHAT = {
    "unreachable": "is unreachable (connection refused)",
    "dns": "has a host name that does not resolve",
    "auth": "refused the API key",
    "model": "does not serve the model",
    "down": "failed call after call past its retries",
}


def endpoint_fix(kind: str, spec: ModelSpec, roles: Sequence[str]) -> str:
    """What to do about an :func:`endpoint_fault` (or ``down``) of the endpoint ``spec`` names."""
    from profocus_graph.models.config import MODEL_ROLES

    everyone = set(roles) >= set(MODEL_ROLES)
    key = "'*" if everyone else (roles[0] if roles else "ROLE")
    used = "" if everyone or len(roles) < 2 else f" (the endpoint of {', '.join(roles)})"

    def setting(field: str, value: str) -> str:
        return f"--set {key}.{field}={value}'" if everyone else f"--set {key}.{field}={value}{used}"

    url = spec.base_url or "the provider's default endpoint"
    if kind == "unreachable":
        return (
            f"start the model server at {url}, or point the roles at a running one with {setting('base_url', 'URL')} "
            "(`profocus models check` tests it)"
        )
    if kind == "dns":
        return f"correct the host name in {url}: {setting('base_url', 'URL')}"
    if kind == "auth":
        if spec.api_key_env:
            return (
                f"check the key in ${spec.api_key_env}, or name the variable that holds this server's key: "
                f"{setting('api_key_env', 'NAME')}"
            )
        return f"this server needs a key: {setting('api_key_env', 'NAME')} and export NAME=<key>"
    if kind == "model":
        return (
            f"{url} does not serve {spec.model_name!r} (or its path is wrong: OpenAI-compatible servers answer "
            f"under …/v1): {setting('model', 'PROVIDER:NAME')} with a name from {url.rstrip('/')}/models"
        )
    return (
        f"check the server at {url} (its logs, its load), or give it more room: {setting('timeout', 'S')}, "
        f"{setting('max_retries', 'N')}"
    )


def endpoint_error(
    kind: str, exc: BaseException | None, *, record: CallRecord, spec: ModelSpec, label: str, roles: Sequence[str]
) -> EndpointError:
    """An :class:`EndpointError` in one paragraph: role/call, provider:model, base URL, the error, the fix."""
    detail = brief(exc) if exc is not None else ""
    url = spec.base_url or "(the provider's default endpoint)"
    fix = endpoint_fix(kind, spec, roles)
    message = f"{record.role}/{record.call}: {label} at {url} {_WHAT.get(kind, 'failed')}: {detail}. Fix: {fix}."
    return EndpointError(
        message, role=record.role, model=label, base_url=spec.base_url, kind=kind, detail=detail, fix=fix
    )
