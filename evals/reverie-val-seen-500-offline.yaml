# Every graph agent with the offline roles on a stable 500-instruction sample of REVERIE (v1) val seen,
# text world; a few minutes, needs the data (PROFOCUS_DATA). Issue 28's one held-out look (evals/README.md).
name: reverie-val-seen-500-offline
description: every graph agent, offline roles, on a stable 500-instruction sample of REVERIE val seen
env: mp3d
dataset: reverie
split: val_seen
seed: 0
limits: {episodes: 500}
shards: 2
concurrency: 8
runs:
  - {agent: profocus}
  - {agent: profocus-no-bdmcts}
  - {agent: profocus-no-pp}
  - {agent: navgpt}
  - {agent: mapgpt}
