env: cube-single-play-oraclerep-v0
data: cache/data/cube-single-200ep
shards: 1
steps: 30000
batch_size: 256
log_interval: 1000
eval_interval: 10000
save_interval: 5000
eval_episodes: 15
progress: false
agent_config:
  actor_hidden: [256, 256, 256, 256]
  value_hidden: [256, 256, 256, 256]
