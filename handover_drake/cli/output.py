"""How every command prints its figures: one JSON object, or an aligned key/value table."""

import json


def print_metrics(metrics: dict, as_json: bool) -> None:
    """Print ``metrics`` as one JSON line or as a table (floats with 4 decimals)."""
    if as_json:
        print(json.dumps(metrics))
        return
    width = max(len(k) for k in metrics)
    for key, value in metrics.items():
        shown = f"{value:.4f}" if isinstance(value, float) else str(value)
        print(f"{key:<{width}}  {shown}")
