"""``glpk``: GLPK 5.0 through ``swiglpk`` (its C API from a binary wheel), in process, on the
model's free MPS file (MILP only).

GLPK's MPS reader does not know the ``OBJSENSE`` section Pyomo writes (minimisation is the
default, so the section is dropped). ``glp_intopt`` runs with its presolver, the time limit in
milliseconds and the relative gap; a stop at that gap (``GLP_EMIPGAP``) is optimal to the gap.
GLPK's API gives no dual bound but the optimum once it proves one. GLPK takes no start here.
"""

from __future__ import annotations

from typing import Any

from bendbench.ground.options import ModelClass

from .base import Kind, ModelSize, Runner, availability
from .solver import ModelInput, Outcome, solver_adapter

#: None when swiglpk imports.
available = availability("swiglpk", "pip install swiglpk (the project's [glpk] extra)")


@solver_adapter(Runner(
    name="glpk", kind=Kind.EXACT, summary="GLPK (swiglpk) on MPS, in process (MILP)",
    model_classes=frozenset({ModelClass.MILP}), formats=("mps",), accepts_start=False,
    available=available, ))
class GlpkAdapter:
    """What GLPK does its own way (:class:`bendbench.runners.solver.Adapter`)."""

    infinity = 1e30

    def __init__(self) -> None:
        import swiglpk

        self.glp = swiglpk
        self.errors = (RuntimeError,)
        self.parm: Any = None
        self.code = 0

    def version(self) -> str:
        """GLPK's version."""
        return str(self.glp.glp_version())

    def open(self, inp: ModelInput) -> Any:
        """The MPS file (without OBJSENSE) read into a new problem; a file GLPK cannot read
        is a RuntimeError."""
        glp = self.glp
        assert inp.path is not None
        text = inp.path.read_text()
        inp.path.write_text(text.replace("OBJSENSE\n MIN\n", ""))
        glp.glp_term_out(glp.GLP_OFF)
        lp = glp.glp_create_prob()
        if glp.glp_read_mps(lp, glp.GLP_MPS_FILE, None, str(inp.path)) != 0:
            glp.glp_delete_prob(lp)
            raise RuntimeError(f"GLPK could not read {inp.path.name}")
        return lp

    def size(self, m: Any) -> ModelSize:
        """Columns and rows (GLPK has no size limit)."""
        return ModelSize(self.glp.glp_get_num_cols(m), self.glp.glp_get_num_rows(m),
                         self.is_mip(m), False)

    def configure(self, m: Any, time_limit: float, threads: int, gap: float) -> None:
        """The MIP parameters: presolver on, time limit (ms), relative gap, quiet."""
        glp = self.glp
        parm = glp.glp_iocp()
        glp.glp_init_iocp(parm)
        parm.presolve = glp.GLP_ON
        parm.tm_lim = max(1, int(time_limit * 1000))
        parm.mip_gap = gap
        parm.msg_lev = glp.GLP_MSG_OFF
        self.parm = parm

    def is_mip(self, m: Any) -> bool:
        """Whether a column is integer."""
        return self.glp.glp_get_num_int(m) > 0

    def set_start(self, m: Any, inp: ModelInput) -> float | None:
        """GLPK takes no start here (the runner says so)."""
        return None

    def watch(self, m: Any, incumbents: list[float]) -> None:
        """No incumbent callback is set."""

    def optimize(self, m: Any) -> None:
        """``glp_intopt``."""
        self.code = int(self.glp.glp_intopt(m, self.parm))

    def outcome(self, m: Any, is_mip: bool) -> Outcome:
        """The MIP status; the objective is GLPK's bound only once it is proven optimal."""
        glp = self.glp
        st = glp.glp_mip_status(m)
        # glp_intopt stops with GLP_EMIPGAP once the relative gap is reached: optimal to the
        # gap asked for, though its status stays "feasible"
        optimal = st == glp.GLP_OPT or (st == glp.GLP_FEAS and self.code == glp.GLP_EMIPGAP)
        has_sol = st in (glp.GLP_OPT, glp.GLP_FEAS)
        obj = float(glp.glp_mip_obj_val(m)) if has_sol else None
        names = {glp.GLP_OPT: "optimal", glp.GLP_FEAS: "feasible", glp.GLP_NOFEAS:
                 "infeasible", glp.GLP_UNDEF: "undefined"}
        return Outcome(optimal, st == glp.GLP_NOFEAS, has_sol, objective=obj,
                       bound=obj if st == glp.GLP_OPT else None,
                       message=f"glpk {names.get(st, st)} (glp_intopt returned {self.code})")

    def values(self, m: Any, inp: ModelInput) -> dict[str, float]:
        """Column values by name."""
        glp = self.glp
        return {glp.glp_get_col_name(m, j): float(glp.glp_mip_col_val(m, j))
                for j in range(1, glp.glp_get_num_cols(m) + 1)}

    def is_size_error(self, exc: BaseException) -> bool:
        """GLPK has no size limit."""
        return False

    def close(self, m: Any) -> None:
        """``glp_delete_prob``."""
        self.glp.glp_delete_prob(m)
