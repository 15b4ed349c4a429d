"""Training from the YAML configs: the loop (`trainer`), configs, callbacks, warm starts, sweeps."""
