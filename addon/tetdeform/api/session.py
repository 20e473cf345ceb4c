"""Session: a Deformation kept bound while its handles move (live editing, scripted rigs)."""
from . import validate as check
from .deform import Deformation
from .loader import native


class Session:
    """A Deformation kept bound while its handles move: live editing, scripted rigs.

    The solver's state (constraint system, Hessian pattern, factorization or preconditioner,
    positions, blend weights) is kept between calls. update(targets, seconds) gives the handle
    groups new targets, of the kinds the Deformation has (a 4x4 transform or (k, 3) positions per
    group; None keeps a group's) and iterates for about `seconds` (at least one iteration),
    warm-started from the current positions. positions are flip-free after every call; a target
    too far for one call is reached over several (the continuation), and once done the shape is
    that of a fresh solve of the same targets."""

    def __init__(self, problem):
        if not isinstance(problem, Deformation):
            raise ValueError(f"a Session binds a Deformation, got {type(problem).__name__}")
        self.problem = problem
        self._constraints = native.Constraints(problem.constraints)
        self._session = native.Session(problem.mesh.native, self._constraints, problem.start,
                                       problem.metric, problem.options, problem.volume_stiffness,
                                       problem.tet_scale, problem.examples, problem.example_rest,
                                       problem.include_rest)
        self._last = None
        self._points = None

    def set_targets(self, targets):
        """New targets (a list, one per handle group, None to keep it); the handles go on from
        where they are now."""
        p = self.problem
        if not isinstance(targets, (list, tuple)) or len(targets) != len(p.handle_groups):
            raise ValueError(f"{len(p.handle_groups)} handle groups need a list of "
                             f"{len(p.handle_groups)} targets (None keeps one)")
        checked = []
        for name, group, kind, target in zip(p.handle_names, p.handle_groups, p.transforms,
                                             targets):
            if target is None:
                checked.append(None)
            elif kind is not None:  # a transform group: it keeps taking transforms
                checked.append(check.transform(target, f"the transform of {name}"))
            else:
                checked.append(check.points(target, f"the targets of {name}", len(group)))
        for index, kind, target in zip(p.native_groups, p.transforms, checked):
            if target is None:
                continue
            if kind is not None:
                self._constraints.set_transform(index, target)
            else:
                self._constraints.set_targets(index, target)
        self._session.set_constraints(self._constraints)

    def step(self, seconds=0.025):
        """Iterates for about `seconds` (0: the problem's time_limit_seconds, or until done).
        Returns the run's figures: status, iterations, cg_iterations, seconds, reached (the
        current targets are reached), done (nothing left to do at them), handle_error."""
        seconds = float(seconds)
        if not seconds >= 0.0:
            raise ValueError(f"seconds must be >= 0, got {seconds}")
        r = self._session.run(seconds)
        self._last = r
        self._points = None
        return {"status": r["status"], "iterations": r["iterations"],
                "cg_iterations": r["cg_iterations"], "seconds": r["seconds"],
                "reached": r["reach_iterations"] > 0, "done": self._session.done,
                "handle_error": r["handle_error"]}

    def update(self, targets=None, seconds=0.025):
        """set_targets(targets) unless None, then step(seconds)."""
        if targets is not None:
            self.set_targets(targets)
        return self.step(seconds)

    done = property(lambda self: self._session.done,
                    doc="True when the shape has settled at the current targets")
    positions = property(lambda self: self._session.positions,
                         doc="(#V, 3) current mesh (or cage) positions, flip-free")

    def points(self, out=None):
        """(#P, 3) positions of the points the problem indexes: the embedded points through the
        embedding (into out, a C-contiguous float64 (#P, 3) array, when given), else the mesh's
        own."""
        X = self.positions
        if self.problem.embedding is None:
            if out is not None:
                out[...] = X
                return out
            return X
        return self.problem.embedding.apply(X, out=out)

    def result(self):
        """The DeformResult of the current positions, with the last step's figures (quality
        measured now). ok is False until the current targets are reached."""
        if self._last is None:
            self.step()
        r = dict(self._last, positions=self.positions)
        return self.problem.result_of(r)
