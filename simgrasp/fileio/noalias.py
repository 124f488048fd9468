"""A numba compiler pipeline that marks a kernel's pointer arguments `noalias`."""

from __future__ import annotations

from numba.core.compiler import CompilerBase, DefaultPassBuilder
from numba.core.compiler_machinery import FunctionPass, register_pass
from numba.core.typed_passes import NopythonTypeInference


@register_pass(mutates_CFG=False, analysis_only=True)
class _NoAlias(FunctionPass):
    _name = "simgrasp_noalias"

    def __init__(self) -> None:
        FunctionPass.__init__(self)

    def run_pass(self, state) -> bool:  # type: ignore[no-untyped-def]
        state.flags.noalias = True
        return False


class NoAliasCompiler(CompilerBase):
    def define_pipelines(self):  # type: ignore[no-untyped-def]
        pm = DefaultPassBuilder.define_nopython_pipeline(self.state)
        pm.add_pass_after(_NoAlias, NopythonTypeInference)
        pm.finalize()
        return [pm]
