"""The stage and its periodic tasks: when each runs, and how often it ran (standard library only).

A task (guards, history, compaction check) runs at the first controller call at least its period after
its previous run, the first time at the stage's first call; ``task_runs`` counts its runs per stage.  The
end-of-stage guard check (``END_GUARDS``) is counted there too, once per stage that ended normally, a periodic
cell's runaway check (``RUNAWAY``) at every call, and a compaction's growth (``GROWTH``) at every call while it grows.
"""

#: The count, in ``task_runs[stage]``, of the guard checks on a stage's final state.
END_GUARDS = "end_guards"
#: The count of a periodic cell's runaway checks (``guards.Guards.runaway``, every controller call there).
RUNAWAY = "runaway"
#: The count of a compaction's growth calls (``growth.Growth.call``, every controller call while it grows).
GROWTH = "growth"


def stage_periods(params, stage):
    """Task -> period (steps) of the periodic tasks of ``stage``, from the engine's input ``params``."""
    periods = {"guards": int(params["guards"]["check_period"])}
    if "history" in params["scene"]["exports"]:
        periods["history"] = int(params["engine"]["history_period"])
    if stage == "compaction":
        periods["compaction"] = int(params["compaction"]["check_period"])
    return periods


class Schedule:
    """Periodic tasks of the current stage, on steps counted from the stage's start.

    Parameters
    ----------
    state : run_state.ScheduleState
        Stage, its start step, periods, due steps and run counts (saved by checkpoints).
    params : dict
        The engine's input (periods of the tasks).
    """

    def __init__(self, state, params):
        self.state = state
        self.params = params

    @property
    def stage(self):
        return self.state.stage

    def begin(self, name, step):
        """Start stage ``name`` at step ``step``: every task due at its first call."""
        st = self.state
        st.stage = name
        st.stage_start = step
        st.periods = stage_periods(self.params, name)
        st.due = dict((task, 0) for task in st.periods)
        runs = dict((task, 0) for task in st.periods)
        runs[END_GUARDS] = 0
        st.task_runs.setdefault(name, runs)

    def stage_step(self, step):
        """Steps since the stage started."""
        return step - self.state.stage_start

    def due(self, task, stage_step):
        """Whether ``task`` runs now (at ``stage_step``); if so, it is counted and scheduled again."""
        st = self.state
        if task not in st.due or stage_step < st.due[task]:
            return False
        st.due[task] = stage_step + st.periods[task]
        st.task_runs[st.stage][task] += 1
        return True

    def runs(self, task):
        """How many times ``task`` ran in the current stage."""
        return self.state.task_runs[self.state.stage].get(task, 0)

    def count(self, task):
        """Count one run of ``task`` (not periodic) in the current stage."""
        runs = self.state.task_runs[self.state.stage]
        runs[task] = runs.get(task, 0) + 1
