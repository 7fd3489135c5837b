"""What ``python -m llama_cpp.server`` runs here: argument parsing, the answers, SIGINT handling."""

from __future__ import annotations

import argparse
import json
import random
import signal
import sys

from profocus_graph.fake_server import FakeOpenAIServer, Reply, request_schema
from profocus_graph.fake_values import labels_in, random_value

REFUSAL = (
    "1 validation error:\n  {'type': 'literal_error', 'loc': ('body', 'response_format', 'type'), "
    "'msg': \"Input should be 'text' or 'json_object'\", 'input': 'json_schema'}"
)


def answer(body: dict) -> Reply:
    """llama-cpp-python's behaviour, with random values valid for the schema (cut at max_tokens)."""
    fmt = body.get("response_format") or {}
    if fmt.get("type") == "json_schema":
        return Reply.error(500, REFUSAL)
    schema, _ = request_schema(body)
    messages = body.get("messages") or []
    last = messages[-1].get("content") if messages else ""
    rng = random.Random(json.dumps(messages, sort_keys=True))
    text = json.dumps(random_value(schema or {}, rng, labels=labels_in(last if isinstance(last, str) else "")))
    cap = body.get("max_tokens")  # llama-cpp-python knows only the legacy name
    words = text.split(" ")
    cut = cap is not None and len(words) > cap
    content = " ".join(words[:cap]) if cut else text
    completion = {
        "id": "chatcmpl-fake-llama",
        "object": "chat.completion",
        "created": 0,
        "model": body.get("model"),
        "choices": [
            {
                "index": 0,
                "message": {"role": "assistant", "content": content},
                "finish_reason": "length" if cut else "stop",
            }
        ],
        "usage": {
            "prompt_tokens": sum(len(json.dumps(m)) for m in messages) // 4,
            "completion_tokens": len(words[:cap] if cut else words),
            "total_tokens": 0,
        },
    }
    return Reply(body=json.dumps(completion))


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m llama_cpp.server")
    p.add_argument("--model", required=True)
    p.add_argument("--model_alias")
    p.add_argument("--host", default="localhost")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--n_ctx", type=int, default=2048)
    p.add_argument("--n_threads", type=int)
    p.add_argument("--cache")
    args = p.parse_args(argv)
    server = FakeOpenAIServer(script=[answer], repeat_last=True, models=(args.model_alias or args.model,))
    server.host, server.port = args.host, args.port
    server.start()
    print(f"INFO:     Uvicorn running on http://{args.host}:{args.port} (Press CTRL+C to quit)", flush=True)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        print("INFO:     Shutting down", flush=True)
