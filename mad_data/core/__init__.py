"""The core every phase stands on: errors, the config (which composes the stages' options),
the records that cross module boundaries, and file helpers. It imports no stage."""
