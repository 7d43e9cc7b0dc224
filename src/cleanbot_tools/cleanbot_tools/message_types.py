"""Message classes from their type names, and messages as readable text (rosidl_runtime_py is not on PyPI)."""
from __future__ import annotations

import importlib

import numpy as np

from cleanbot_tools.errors import UserError


def import_message_type(type_name: str):
    """The Python class of 'pkg/msg/Name' (also 'pkg/Name'); UserError when it cannot be imported."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise UserError(f"'{type_name}' is not a message type name of the form package/msg/Name")
    package, kind, name = parts
    try:
        module = importlib.import_module(f"{package}.{kind}")
        return getattr(module, name)
    except (ImportError, AttributeError):
        raise UserError(f"message type '{type_name}' is not installed here") from None


def message_to_text(message, max_array: int = 16, indent: int = 0) -> str:
    """YAML-like text of a message; arrays longer than max_array are cut with a count of what was left out."""
    lines = []
    pad = "  " * indent
    for field in message.get_fields_and_field_types():
        value = getattr(message, field)
        if hasattr(value, "get_fields_and_field_types"):
            lines.append(f"{pad}{field}:")
            lines.append(message_to_text(value, max_array, indent + 1))
        elif isinstance(value, (list, tuple, np.ndarray, bytes, bytearray)) or type(value).__name__ == "array":
            lines.append(f"{pad}{field}: {_sequence_to_text(value, max_array, indent)}")
        else:
            lines.append(f"{pad}{field}: {value!r}" if isinstance(value, str) else f"{pad}{field}: {value}")
    return "\n".join(line for line in lines if line)


def _sequence_to_text(value, max_array: int, indent: int) -> str:
    items = list(value)
    shown, rest = items[:max_array], len(items) - max_array
    if shown and hasattr(shown[0], "get_fields_and_field_types"):
        pad = "  " * (indent + 1)
        text = "".join(f"\n{pad}-\n{message_to_text(item, max_array, indent + 2)}" for item in shown)
    else:
        text = "[" + ", ".join(str(item) for item in shown) + "]"
    return text + (f" ... ({rest} more of {len(items)})" if rest > 0 else "")
