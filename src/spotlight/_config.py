"""The base of every settings object: frozen pydantic, bad values an ``InvalidInputError``.

Every operator's config (``PoseConfig``, ``RefineConfig``, ``PipelineConfig`` ...) derives from
:class:`FrozenConfig`, so building one from keywords, a dict or JSON with an impossible value
raises :class:`~spotlight.errors.InvalidInputError` whose ``argument`` is the field's path
(the top-level field; the message gives the full path, ``detect.conf``) — a :class:`ValueError`
and a ``SpotlightError``, like every
other bad input — never pydantic's own ``ValidationError``.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError
from typing_extensions import Self

from spotlight.errors import InvalidInputError

__all__ = ["FrozenConfig", "invalid_input_from"]


def invalid_input_from(exc: ValidationError, model: str) -> InvalidInputError:
    """The :class:`InvalidInputError` for a pydantic ``ValidationError`` of ``model``.

    The message lists every failing field by its dotted path (``detect.conf``) with pydantic's
    reason and the value it got; the ``argument`` is the first failing top-level field (or the
    argument a validator's own ``InvalidInputError`` named).
    """
    fields, parts = [], []
    for err in exc.errors():
        cause = (err.get("ctx") or {}).get("error")
        loc = ".".join(str(p) for p in err["loc"])
        top = str(err["loc"][0]) if err["loc"] else ""
        if not loc and isinstance(cause, InvalidInputError) and cause.argument:
            loc = top = cause.argument
        fields.append(top or model)
        parts.append(f"{loc or model}: {err['msg']} (got {err.get('input')!r:.80})")
    return InvalidInputError(
        f"{model}: " + "; ".join(parts), argument=fields[0] if fields else None
    )


class FrozenConfig(BaseModel):
    """A frozen pydantic model (unknown fields refused) whose bad values raise ``InvalidInputError``."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    def __init__(self, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as exc:
            raise invalid_input_from(exc, type(self).__name__) from None

    def __setattr__(self, name: str, value: Any) -> None:
        raise InvalidInputError(
            f"{type(self).__name__} is frozen: make a changed copy with "
            f"model_copy(update={{{name!r}: ...}})",
            argument=name,
        )

    @classmethod
    def model_validate(cls, obj: Any, *args: Any, **kwargs: Any) -> Self:
        """Validate a mapping (or object) into the config; bad values raise ``InvalidInputError``."""
        try:
            return super().model_validate(obj, *args, **kwargs)
        except ValidationError as exc:
            raise invalid_input_from(exc, cls.__name__) from None

    @classmethod
    def model_validate_json(
        cls, json_data: str | bytes | bytearray, *args: Any, **kwargs: Any
    ) -> Self:
        """Validate a JSON document into the config; bad values raise ``InvalidInputError``."""
        try:
            return super().model_validate_json(json_data, *args, **kwargs)
        except ValidationError as exc:
            raise invalid_input_from(exc, cls.__name__) from None
