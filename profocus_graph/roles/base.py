"""What every role call reports, and the base class roles share.

A role is any LangChain ``Runnable`` from a contract input to a contract output. The graph's nodes
call roles through :func:`call_role`, which returns the output *and* a :class:`CallRecord` (tokens,
images, pixels, seconds, retries, cache hits, fallbacks, prompt reference). Roles derived from
:class:`Role` fill the record themselves; any other Runnable gets a record with what can be seen
from outside (seconds only), so a user's own implementation still stands in.
"""

from __future__ import annotations

import time
from abc import abstractmethod
from typing import Any, Generic, TypeVar

from langchain_core.runnables import Runnable, RunnableConfig

from profocus_graph.contracts import CallRecord

__all__ = ["Role", "call_role"]

In = TypeVar("In")
Out = TypeVar("Out")


class Role(Runnable[In, Out], Generic[In, Out]):
    """Base for roles that report a :class:`CallRecord` with each output."""

    role: str = "role"
    call_name: str = "call"

    @abstractmethod
    async def acall(self, input: In, config: RunnableConfig | None = None) -> tuple[Out, CallRecord]:
        """Run the role and return its output with the record of what it cost."""

    def call(self, input: In, config: RunnableConfig | None = None) -> tuple[Out, CallRecord]:
        """Synchronous :meth:`acall` (runs an event loop; do not use inside one)."""
        import asyncio

        return asyncio.run(self.acall(input, config))

    def invoke(self, input: In, config: RunnableConfig | None = None, **kwargs: Any) -> Out:
        return self.call(input, config)[0]

    async def ainvoke(self, input: In, config: RunnableConfig | None = None, **kwargs: Any) -> Out:
        return (await self.acall(input, config))[0]


async def call_role(
    runnable: Runnable, input: Any, *, role: str, call: str, config: RunnableConfig | None = None
) -> tuple[Any, CallRecord]:
    """Call any role implementation and return ``(output, record)`` (the record says when it started)."""
    started = time.time()
    acall = getattr(runnable, "acall", None)
    if acall is not None:
        out, record = await acall(input, config)
        if record.started_at is None:
            record.started_at = round(started, 6)
        return out, record
    t0 = time.perf_counter()
    out = await runnable.ainvoke(input, config)
    seconds = time.perf_counter() - t0
    record = CallRecord(
        role=role, call=call, model=type(runnable).__name__, seconds=seconds, started_at=round(started, 6)
    )
    return out, record
