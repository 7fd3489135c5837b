"""The two baselines the paper compares against, as pure text builders the graph's nodes call.

:mod:`.navgpt` (NavGPT-style: per-direction text, a history of thoughts, actions and scene sentences)
and :mod:`.mapgpt` (MapGPT-style: numbered places, one view per place, a topological map and a plan
carried between steps). Nothing here imports LangGraph or calls a model.
"""
