"""A stand-in for llama-cpp-python (tests only): ``python -m llama_cpp.server`` serves the fake model
server the way llama-cpp-python's server answers on this machine — ``response_format`` of type
``json_schema`` refused with HTTP 500 naming ``response_format``, JSON mode with a schema answered,
replies cut at ``max_tokens`` with ``finish_reason: length``, any model name served under its alias."""

__version__ = "0.0.0-fake"
