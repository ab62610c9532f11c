# Run config: the loop and logging. Command-line flags override these.
controller: ntsmc
gains: default       # docs/control.md: robust over the 44-plant grid; `paper` reproduces Table 1
rig: sim
period_s: 0.1          # the tank's time constant is 35 s; faster only amplifies derivative noise
speed: "1"
log_dir: runs
queue_capacity: 65536  # samples buffered for the log writer before any is dropped
writer_interval_s: 0.02
chunk_interval_s: 1.0  # a sample reaches the file within this (the loss bound if killed)
max_consecutive_misses: 10
status_interval_s: 1.0
