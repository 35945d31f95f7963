"""When the shear stops: at the target axial strain, or once the steady window's (q/p)* is known to
``loading.target_ci`` (numpy only, with ``steady``).

The sequential rule is checked at window lengths growing by ``TARGET_GROWTH`` (ever more rarely, to limit
the optimism of stopping at a lucky moment), from the first check with at least 10 x
``min_independent_samples`` rows; it may stop only with n / tau >= ``min_independent_samples``.
"""

import math

import numpy as np

if __package__:  # the host's import, granscalp.yade_scripts.stop_rule
    from granscalp.yade_scripts import steady
    from granscalp.yade_scripts.contract import HISTORY_COLUMNS, STAGES
else:  # the engine's, by plain name beside the script in the run folder
    import steady
    from contract import HISTORY_COLUMNS, STAGES

#: Each stopping check waits until the window is this many times longer than at the previous one.
TARGET_GROWTH = 1.5

_STAGE, _STRAIN = HISTORY_COLUMNS.index("stage"), HISTORY_COLUMNS.index("strain")
_STRESS = [HISTORY_COLUMNS.index(c) for c in ("sxx", "syy", "sxy")]


class StopRule:
    """The shear's stopping rule.

    Parameters
    ----------
    state : run_state.StopState
        The rule's state (saved by checkpoints).
    loading : dict
        The resolved ``loading`` section: ``axial_strain``, ``target_ci``, ``min_independent_samples``,
        ``steady_state_start``.
    history_period : int
        Steps between rows of the dense series.
    """

    def __init__(self, state, loading, history_period):
        self.state = state
        self.loading = loading
        self.history_period = int(history_period)

    def start(self):
        """Set the rule up at the start of the shear."""
        st = self.state
        st.finished = False
        st.target_ci = self.loading["target_ci"]
        st.min_n_eff = int(self.loading["min_independent_samples"])
        st.window_start = float(self.loading["steady_state_start"])
        st.window_step0, st.target_due, st.target_checks, st.target_met = None, 0, [], False

    def strain_reached(self, strain):
        """Whether the axial strain ``strain`` reached ``loading.axial_strain`` (the shear then finishes)."""
        if strain >= float(self.loading["axial_strain"]):
            self.state.finished = True
            return True
        return False

    def target_reached(self, stage_step, strain, history):
        """Whether the window's interval reached ``target_ci`` (the shear then finishes).

        Parameters
        ----------
        stage_step : int
            Steps since the shear started.
        strain : float
            Axial strain now.
        history : list of list of float
            The dense series so far (rows of ``contract.HISTORY_COLUMNS``).
        """
        st = self.state
        if st.target_ci is None or strain < st.window_start:
            return False
        if st.window_step0 is None:
            st.window_step0 = stage_step
            st.target_due = stage_step + 10 * st.min_n_eff * self.history_period
        if stage_step < st.target_due:
            return False
        shear = STAGES.index("shear")
        rows = [r for r in history if r[_STAGE] == shear and r[_STRAIN] >= st.window_start]
        a = np.asarray(rows, dtype=float)
        p, q = steady.p_q(*(a[:, c] for c in _STRESS))
        estimate = steady.mean_error(q / p)
        half = steady.Z95 * estimate["sem"]
        st.target_checks.append(
            {
                "strain": strain,
                "rows": len(rows),
                "half_width": half,
                "n_eff": estimate["n_eff"],
                "qp_star": estimate["mean"],
            }
        )
        met = estimate["n_eff"] >= st.min_n_eff and half <= st.target_ci
        if met:
            st.target_met = True
            st.finished = True
        length = stage_step - st.window_step0
        st.target_due = st.window_step0 + int(math.ceil(TARGET_GROWTH * max(length, 1)))
        return met
