"""The planner: from a plan and what is known so far, which units are needed next, and what they say.

:meth:`Planner.analyse` takes a ``lookup(config) -> Record | FAILED | None`` (the sweep's, which
queues what is missing, or the report's, which reads the store only) and returns an
:class:`Analysis`: the reference flutter speed, the flutter searches, each scheme's stability scan,
and the units still needed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from benchsuite.flutter import in_band, root_status
from benchsuite.store import CorruptResult, Record, config_key, search_key
from benchsuite.sweep.plan import case_from_config, flutter_config, stability_config
from benchsuite.sweep.stability import StabilityScan, bounded_verdict, is_failed, least_damped_oscillatory, verdict


@dataclass
class SchemeStability:
    """One scheme's two limits: the accuracy limit (``scan``: the runs at both conditions within the
    band around the converged growth rates) and the stability limit (``bounded``: the run at the
    sub-critical condition does not grow, the paper's sense)."""

    scheme: str
    scan: StabilityScan
    trail: list = field(default_factory=list)       # (N, [(label, V, config, record, passed, why)], passed)
    status: str = "pending"                         # pending | done | failed | no-reference
    conv: dict = field(default_factory=dict)        # label -> (sigma_c, omega_c)
    bounded: StabilityScan | None = None            # the stability limit's scan (sub-critical runs only)
    bounded_trail: list = field(default_factory=list)   # (N, label, V, config, record, passed, why)
    bounded_status: str = "pending"                 # pending | done | failed | no-reference

    def accuracy(self) -> tuple[int | None, int | None, list[int]]:
        """The accuracy limit as a claim about every tested N above it (:meth:`StabilityScan.claimed`)."""
        return self.scan.claimed()

    def stability(self) -> tuple[int | None, int | None, list[int]]:
        """The stability limit as a claim about every tested N above it."""
        return self.bounded.claimed() if self.bounded is not None else (None, None, [])


@dataclass
class Analysis:
    """What a plan's known units say: references, flutter results, stability outcomes."""

    plan: dict
    reference: dict = field(default_factory=dict)
    flutter: dict = field(default_factory=dict)       # (scheme, N) -> (config, Record | FAILED | None)
    stability: dict = field(default_factory=dict)     # scheme -> SchemeStability
    needed: list = field(default_factory=list)        # configs needed now and not known
    later: list = field(default_factory=list)         # flutter searches waiting for a coarser N's root (their seed)
    scanning: dict = field(default_factory=dict)      # needed units that are a scan's next N: key -> its verdicts so far
    complete: bool = False
    omega_ref: float = math.nan                       # the reference flutter frequency fixing dt = T_f / N
    vstar0: float = math.nan                          # where every flutter search starts
    natural_frequencies: tuple = ()                   # the structure's in-vacuo frequencies (units of omega_ref), ascending
    conditions: list = field(default_factory=list)    # [(label, V*)] of the stability runs
    conv_source: str = ""                             # "exact" or "finest": where sigma_c, omega_c come from
    conv_schemes: dict = field(default_factory=dict)  # label -> schemes whose finest-N runs gave sigma_c ("finest")


class Planner:
    """Turns a plan and a ``lookup(config) -> Record | FAILED | None`` into the units needed next."""

    def __init__(self, plan: dict, registry=None) -> None:
        from benchsuite.plugins import default_registry
        from benchsuite.simulate import flutter_frequency, reference_flutter
        from benchsuite.structure import structure_from_case

        self.plan = plan
        self.registry = registry or default_registry()
        solver_cls = self.registry.solver(plan["solver"]["name"])
        case = case_from_config(plan["case"], plan["solver"]["name"], plan["case_vstar"], plan.get("case_source"),
                                self.registry)
        flow = solver_cls(**plan["solver"]["settings"])            # queried, never prepared here
        self.case, self.flow = case, flow
        vref, _, source = reference_flutter(case, flow)       # the case file's for this solver, else exact
        self.has_reference = vref is not None
        self.ref_vstar = float(vref) if vref is not None else None
        self.ref_source = source
        self.vstar0 = float(plan["search_start"]) if plan.get("search_start") is not None else \
            self.ref_vstar if vref is not None else float(plan["case_vstar"])
        self.omega_ref = float(flutter_frequency(case, flow))
        self.structure = structure_from_case(case)
        self.monolithic = (lambda v: flow.monolithic_matrix(case, self.structure, v))
        self._configs: dict[tuple, dict] = {}
        self._keys: dict[int, str] = {}
        self._exact: dict[float, tuple[float, float] | None] = {}

    def config(self, kind: str, scheme: str, n: int, v: float) -> dict:
        """The unit configuration (one object per unit, so that its key is hashed once)."""
        k = (kind, scheme, int(n), float(v))
        cfg = self._configs.get(k)
        if cfg is None:
            build = flutter_config if kind == "flutter" else stability_config
            cfg = self._configs[k] = build(self.plan, scheme, n, v)
            self._keys[id(cfg)] = config_key(cfg)
        return cfg

    def key_of(self, cfg: dict) -> str:
        return self._keys.get(id(cfg)) or config_key(cfg)

    # -- the stability conditions ---------------------------------------------------------------
    def conditions(self, vref: float) -> list[tuple[str, float]]:
        f = self.plan["stability"]["fraction"]
        return [(f"{f:g} V_f", f * vref), ("V_f", vref)]

    def exact_growth(self, v: float) -> tuple[float, float] | None:
        if v not in self._exact:
            S = self.monolithic(v)
            self._exact[v] = None if S is None else least_damped_oscillatory(S)
        return self._exact[v]

    def _converged_growth(self, an: Analysis, vref: float, need: Callable[[dict], Any]) -> dict:
        """``label -> (sigma_c, omega_c)`` at each stability condition: exact where the flow solver gives
        its coupled linear system, else the median over the plan's schemes of their runs at the finest N
        that stay bounded and turn at the flutter frequency (within ``PARASITIC_BAND`` of ``omega_ref``: a
        scheme whose parasitic mode grows even there is no reference).  ``None``: runs pending; ``()``: no
        run qualifies.  Which schemes counted goes to ``an.conv_schemes``."""
        ns = self.plan["n_per_period"]
        out: dict = {}
        for label, v in self.conditions(vref):
            ex = self.exact_growth(v)
            if ex is not None:
                out[label], an.conv_source = ex, "exact"
                continue
            an.conv_source = "finest"
            samples, names, waiting = [], [], False
            for scheme in self.plan["schemes"]:
                rec = need(self.config("stability", scheme, ns[-1], v))
                if rec is None:
                    waiting = True
                    continue
                if is_failed(rec) or rec.result.get("status") != "ok":
                    continue
                g, w = rec.result.get("growth_rate"), rec.result.get("frequency")
                if g is None or not math.isfinite(g) or not in_band(w, self.omega_ref):
                    continue
                samples.append((g, w))
                names.append(scheme)
            an.conv_schemes[label] = names
            if waiting:
                out[label] = None
            elif samples:
                a = np.array(samples)
                out[label] = (float(np.median(a[:, 0])), float(np.median(a[:, 1])))
            else:
                out[label] = ()
        return out

    # -- the analysis -------------------------------------------------------------------------------
    def seed(self, scheme: str, coarser: tuple[int, float] | None, n: int) -> float:
        """Where the search of ``scheme`` at ``n`` starts under the plan's ``seed = "coarser"``: the
        plan's start (its converged estimate of the root) where the scheme has no flutter root at the
        next coarser N; else that root's distance from the start shrunk by the scheme's declared order
        ``p``, ``start + (V(N_c) - start) (N_c / N)^p`` (an error ``C N^-p``).  It lies between the two.
        Rounded to six digits (it is part of the unit's configuration)."""
        if coarser is None:
            return self.vstar0
        nc, rc = coarser
        p = float(getattr(self.registry.scheme(scheme), "order", 1) or 1)
        return round(self.vstar0 + (rc - self.vstar0) * (nc / n) ** p, 6)

    def analyse(self, lookup: Callable[[dict], Any], kept: Callable[[dict], bool] | None = None) -> Analysis:
        """What is known and what is needed.  ``kept(config)`` (:func:`kept_searches`): whether a
        flutter search from the plan's start is stored or begun, so that under ``seed = "coarser"``
        it is kept as it is rather than seeded; every caller asks the same store the same way."""
        plan = self.plan
        an = Analysis(plan=plan, omega_ref=self.omega_ref, vstar0=self.vstar0,
                      natural_frequencies=tuple(float(w) for w in self.structure.natural_frequencies()))
        tables = plan["tables"]
        needed: list[dict] = []
        seen: set[str] = set()

        def need(cfg: dict) -> Any:
            rec = lookup(cfg)
            if rec is None:
                k = self.key_of(cfg)
                if k not in seen:
                    seen.add(k)
                    needed.append(cfg)
            return rec

        # flutter searches: for the convergence and cost tables, and for a converged reference
        ns = plan["n_per_period"]
        want_all = "convergence" in tables or "cost" in tables
        want_ref = "stability" in tables and not self.has_reference
        seeding = plan.get("seed") == "coarser"
        for scheme in plan["schemes"]:
            coarser: tuple[int, float] | None = None   # (N, V*_f): the scheme's root at the last N searched
            waiting = False                            # a coarser N's search is not known yet
            for n in ns:
                if not (want_all or (want_ref and n == ns[-1])):
                    continue
                cfg = self.config("flutter", scheme, n, self.vstar0)
                if seeding and not (kept and kept(cfg)):
                    if waiting:                    # its seed comes from that search's root
                        an.flutter[(scheme, n)] = (cfg, None)
                        an.later.append(cfg)
                        continue
                    cfg = self.config("flutter", scheme, n, self.seed(scheme, coarser, n))
                rec = need(cfg)
                an.flutter[(scheme, n)] = (cfg, rec)
                if rec is None:
                    waiting = True
                else:
                    ok = isinstance(rec, Record) and root_status(rec.result, self.omega_ref) == "ok"
                    coarser = (n, float(rec.result["flutter_speed_index"])) if ok else None

        # the reference flutter speed
        if self.has_reference:
            kind = "case" if "flutter_speed_index" in self.case.reference(self.flow.name) else "exact"
            an.reference = {"vstar": self.ref_vstar, "frequency": self.omega_ref, "source": self.ref_source, "kind": kind,
                            "note": "benchsuite.simulate.reference_flutter: the case file's [reference.<solver>], "
                                    "else the flow solver's exact linear reference"}
        else:
            finest = [an.flutter.get((s, ns[-1]), (None, None))[1] for s in plan["schemes"]]
            if all(r is not None for r in finest):
                vals = [v for _, v in finest_roots(an)]
                if vals:
                    an.reference = {"vstar": float(np.median(vals)), "frequency": self.omega_ref, "kind": "converged",
                                    "source": f"converged: median over {len(vals)} schemes of V*_f at N = {ns[-1]}",
                                    "note": "no reference flutter point for this case and solver"}
        vref = an.reference.get("vstar")
        if vref is not None:
            an.conditions = self.conditions(vref)

        # stability scans
        if "stability" in tables:
            st = plan["stability"]
            common = self._converged_growth(an, vref, need) if vref is not None else {}
            for scheme in plan["schemes"]:
                n_min = st.get("n_min", {}).get(scheme) or max(self.registry.scheme(scheme).min_steps_per_period, 4)
                ss = SchemeStability(scheme, StabilityScan(n_min, ns[-1], st["grid_ratio"]),
                                     bounded=StabilityScan(n_min, ns[-1], st["grid_ratio"]))
                an.stability[scheme] = ss
                if vref is None:
                    ss.status = "no-reference" if all(r is not None for r in
                                                      [an.flutter.get((s, ns[-1]), (None, None))[1] for s in plan["schemes"]]) else "pending"
                    ss.bounded_status = ss.status
                    continue
                conds = self.conditions(vref)
                self._scan_bounded(an, ss, scheme, conds[0], need)
                # converged growth rates: exact, else the median over the schemes at the finest N
                if any(common[label] is None for label, _ in conds):
                    continue  # pending
                if any(common[label] == () for label, _ in conds):
                    ss.status = "no-reference"
                    continue
                ss.conv = {label: common[label] for label, _ in conds}
                scale = max(abs(ss.conv[conds[0][0]][0]), 1e-3 * ss.conv[conds[0][0]][1])
                while True:
                    n = ss.scan.next_n()
                    if n is None:
                        ss.status = "done"
                        break
                    entries, waiting, failed = [], False, False
                    for label, v in conds:
                        cfg = self.config("stability", scheme, n, v)
                        rec = need(cfg)
                        if rec is None:
                            self._scan_step(an, cfg, len(ss.trail))
                            waiting = True
                            entries.append((label, v, cfg, None, None, "pending"))
                        elif is_failed(rec):
                            failed = True
                            entries.append((label, v, cfg, rec, False, "failed"))
                        else:
                            passed, why = verdict(rec.result, ss.conv[label], scale, st["tolerance"],
                                                  st["damping_tolerance"])
                            entries.append((label, v, cfg, rec, passed, why))
                    if failed:
                        ss.status = "failed"
                        ss.trail.append((n, entries, None))
                        break
                    if waiting:
                        break
                    passed = all(e[4] for e in entries)
                    ss.trail.append((n, entries, passed))
                    ss.scan.feed(n, passed)
        an.needed = needed
        an.complete = not needed and not an.later and all(ss.status in ("done", "failed", "no-reference") and
                                          ss.bounded_status in ("done", "failed", "no-reference")
                                          for ss in an.stability.values())
        return an

    def _scan_step(self, an: Analysis, cfg: dict, depth: int) -> None:
        """Mark ``cfg`` as a scan's next N, ``depth`` verdicts into its scan (the shallowest of the
        scans that ask for it)."""
        key = self.key_of(cfg)
        an.scanning[key] = min(depth, an.scanning.get(key, depth))

    def _scan_bounded(self, an: Analysis, ss: SchemeStability, scheme: str, condition: tuple[str, float],
                      need) -> None:
        """The stability limit's scan: the sub-critical run of each N it asks for, judged bounded or not
        (:func:`~benchsuite.sweep.stability.bounded_verdict`); the units are the accuracy scan's own
        runs at that condition wherever both ask for the same N."""
        label, v = condition
        while True:
            n = ss.bounded.next_n()
            if n is None:
                ss.bounded_status = "done"
                return
            cfg = self.config("stability", scheme, n, v)
            rec = need(cfg)
            if rec is None:
                self._scan_step(an, cfg, len(ss.bounded_trail))
                return                                   # pending
            if is_failed(rec):
                ss.bounded_trail.append((n, label, v, cfg, rec, False, "failed"))
                ss.bounded_status = "failed"
                return
            passed, why = bounded_verdict(rec.result)
            ss.bounded_trail.append((n, label, v, cfg, rec, passed, why))
            ss.bounded.feed(n, passed)


def kept_searches(store, plan: dict) -> Callable[[dict], bool] | None:
    """:meth:`Planner.analyse`'s ``kept`` for ``plan`` in ``store``: a flutter search's configuration
    is kept where a record of it that did not fail is stored, or runs of it were stored before this
    call (a search begun); ``None`` where the plan does not seed its searches.  Neither ``--force``
    nor a sweep's retry rules change it, and each configuration is asked once (a decision stays)."""
    if plan.get("seed") != "coarser":
        return None
    begun = set(store.search_runs(plan["case"]["name"], plan["solver"]["name"]))
    memo: dict[str, bool] = {}

    def kept(cfg: dict) -> bool:
        key = config_key(cfg)
        if key not in memo:
            try:
                rec = store.load(cfg)
            except CorruptResult:
                rec = None
            memo[key] = (rec is not None and rec.status != "failed") or search_key(cfg) in begun
        return memo[key]

    return kept


def finest_roots(an: Analysis) -> list[tuple[str, float]]:
    """``(scheme, V*_f)`` of the known flutter searches at the plan's finest N whose root is a flutter mode's."""
    n = an.plan["n_per_period"][-1]
    out = []
    for s in an.plan["schemes"]:
        rec = an.flutter.get((s, n), (None, None))[1]
        if isinstance(rec, Record) and root_status(rec.result, an.omega_ref) == "ok":
            out.append((s, rec.result["flutter_speed_index"]))
    return out
