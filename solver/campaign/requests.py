"""What rule run_case asks the scheduler for, case by case (solver.runtime.cost), from the cases
resolved once by the plan; and the table of it that a campaign prints before its jobs."""
from __future__ import annotations

import sys

from snakemake.exceptions import WorkflowError

from solver.runtime.cost import scheduler_request


def scheduler_requests(config, cases):
    """{run: (resolved case, solver.runtime.cost.scheduler_request dict, spec)} for every run of a
    matrix, from its cases resolved once ({run: (spec, raw, case)}, resolve_matrices); raises
    WorkflowError for a case whose memory request does not fit one node."""
    cluster = config["cluster"]
    node_mb = cluster["node_memory_gb"] * 1000.0
    max_min = cluster["max_runtime_hours"] * 60.0
    out = {}
    for run, (spec, _raw, case) in cases.items():
        req = scheduler_request(case, config["threads_per_run"], cluster)
        if req["mem_mb"] > node_mb:
            raise WorkflowError(
                f"invalid campaign config: case {run} needs mem_mb = "
                f"{req['mem_mb']} (estimated peak {req['estimate_mb']:.0f} MB, "
                f"cluster.memory_safety = {cluster['memory_safety']:g}), more than one node "
                f"has (cluster.node_memory_gb = {cluster['node_memory_gb']:g}); lower the "
                "resolution or raise cluster.node_memory_gb")
        if req["runtime"] > max_min + 1e-9:
            raise WorkflowError(
                f"solver.runtime.cost.scheduler_request: case {run} asks for "
                f"{req['runtime']} min per submission, more than cluster.max_runtime_hours = "
                f"{cluster['max_runtime_hours']:g} h")
        out[run] = (case, req, spec)
    return out


def _hours(seconds):
    return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.0f} min"


def requests_table(requests, threads):
    """A few lines for stderr: what run_case will ask the scheduler for, case by case."""
    head = ("liquid", "N", "particles", "est. wall", "runtime/submission", "submissions", "mem_mb",
            "note")
    worst = {}  # one line per (liquid, N): the largest request over its sweep and realizations
    for case, req, spec in requests.values():
        key = (spec["liquid"], spec["N"])
        if key not in worst or req["runtime"] * req["submissions"] > \
                worst[key][1]["runtime"] * worst[key][1]["submissions"]:
            worst[key] = (case, req)
    rows = [(liquid, str(n), f"{case.n_fluid:,}", _hours(req["estimate_s"]),
             f"{req['runtime']} min", str(req["submissions"]), str(req["mem_mb"]), req["note"])
            for (liquid, n), (case, req) in worst.items()]
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head) - 1)]
    fmt = "  ".join(f"{{:{'<' if i == 0 else '>'}{w}}}" for i, w in enumerate(widths))
    lines = [f"run_case requests ({threads} thread(s) per run; solver.runtime.cost, config key 'cluster'):"]
    lines += [f"  {fmt.format(*r[:-1])}  {r[-1]}".rstrip() for r in [head, *rows]]
    most = max(req["submissions"] for _, req, _ in requests.values())
    if most > 1:
        lines.append(f"  the longest run needs {most} submissions of its runtime: run with "
                     f"retries >= {most - 1} (profiles/slurm sets retries); each resumes from "
                     "the solver's checkpoint")
    return "\n".join(lines)


def cluster_requests(config, matrices, cases, planning):
    """{(prefix, run): request} of run_case (runtime per submission, submissions, memory) for
    every run of the campaign (config) and of the other matrices, from their resolved ``cases``
    (resolve_matrices); the campaign's table is printed where the workflow is ``planning`` its
    jobs (not again by the job-level Snakemake on a cluster node)."""
    results = config["results"]
    out, requests = {}, None
    for prefix, (cfg, _runs) in matrices.items():
        reqs = scheduler_requests(cfg, cases[prefix])  # {run: (case, request, spec)}
        out.update({(prefix, run): req for run, (_c, req, _s) in reqs.items()})
        if prefix == results:
            requests = reqs
    if planning:
        print(requests_table(requests, config["threads_per_run"]), file=sys.stderr)
    return out
