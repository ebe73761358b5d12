"""Configuration: composing ``conf/`` into ``params.yaml``, loading it, and typed, validated sections."""
