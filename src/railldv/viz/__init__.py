"""Figures: functions that return a matplotlib Figure, take an optional ``ax`` and never
touch global state (no backend switch, no pyplot state left behind)."""
