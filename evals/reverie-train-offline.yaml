# Issue 28's training measurement: ProFocus and w/o BD-MCTS with the offline roles on a stable 1,000-episode
# sample of REVERIE v2 train (text world). Needs the data.
name: reverie-train-offline
description: the offline roles on REVERIE v2 train, stable sample of 1,000 (seed 1)
env: mp3d
dataset: reverie-v2
split: train
seed: 1
limits: {episodes: 1000}
shards: 1
concurrency: 4
runs:
  - {agent: profocus}
  - {agent: profocus-no-bdmcts}
