"""Diderot's semantic types (reference-semantics §2).

Types are frozen values: structural equality is type equality. `real` is
`TensorTy(())`, `vec3` is `TensorTy((3,))`. Fields carry their continuity k
(`None` means unbounded, used for closed-form fields), images and fields their
dimension and shape.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class BoolTy:
    def __str__(self) -> str:
        return "bool"


@dataclass(frozen=True, slots=True)
class IntTy:
    def __str__(self) -> str:
        return "int"


@dataclass(frozen=True, slots=True)
class StringTy:
    def __str__(self) -> str:
        return "string"


@dataclass(frozen=True, slots=True)
class VoidTy:
    def __str__(self) -> str:
        return "void"


@dataclass(frozen=True, slots=True)
class TensorTy:
    shape: tuple[int, ...]

    def __str__(self) -> str:
        names = {(): "real", (2,): "vec2", (3,): "vec3", (4,): "vec4"}
        if self.shape in names:
            return names[self.shape]
        return "tensor[" + ",".join(map(str, self.shape)) + "]"


@dataclass(frozen=True, slots=True)
class FieldTy:
    k: int | None
    dim: int
    shape: tuple[int, ...]

    def __str__(self) -> str:
        k = "" if self.k is None else f"#{self.k}"
        return f"field{k}({self.dim})[{','.join(map(str, self.shape))}]"


@dataclass(frozen=True, slots=True)
class ImageTy:
    dim: int
    shape: tuple[int, ...]

    def __str__(self) -> str:
        return f"image({self.dim})[{','.join(map(str, self.shape))}]"


@dataclass(frozen=True, slots=True)
class KernelTy:
    k: int

    def __str__(self) -> str:
        return f"kernel#{self.k}"


@dataclass(frozen=True, slots=True)
class SeqTy:
    """Fixed sequence `T{n}` (n given) or dynamic sequence `T{}` (n is None)."""

    elem: Type
    n: int | None

    def __str__(self) -> str:
        return f"{self.elem}{{{'' if self.n is None else self.n}}}"


@dataclass(frozen=True, slots=True)
class StrandTy:
    name: str

    def __str__(self) -> str:
        return self.name


Type = BoolTy | IntTy | StringTy | VoidTy | TensorTy | FieldTy | ImageTy | KernelTy | SeqTy | StrandTy

BOOL = BoolTy()
INT = IntTy()
STRING = StringTy()
VOID = VoidTy()
REAL = TensorTy(())
VEC2 = TensorTy((2,))
VEC3 = TensorTy((3,))
VEC4 = TensorTy((4,))


def is_value_type(t: Type) -> bool:
    """Types that can be strand state, outputs and sequence elements."""
    match t:
        case BoolTy() | IntTy() | StringTy() | TensorTy():
            return True
        case SeqTy(elem=e):
            return is_value_type(e)
        case _:
            return False
