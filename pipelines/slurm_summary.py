# The end of a CLUSTER=slurm batch (pipelines/slurm.mk, in the summary job, after
# 'reconstruct --summarize' wrote OUT/summary.json): the chunks of this submission that failed
# (no stamp newer than the submission's chunk list: cancelled, killed, out of time or memory;
# or errors listed in <chunk>.failed) go into summary.json's "cluster" part with their SLURM
# job id, state and the tail of their log; the same as text into SUB/report, and SUB/status
# is 1 when any failed, else 0.
#   python3 slurm_summary.py SUB STATE SUMMARY_JSON ARRAY_JOB_ID LINE
# ingest.mk's writer job calls it too, with SUMMARY_JSON '-' (none: the report only),
# SLURM_PIPELINE_NAME=ingest.mk (the messages' prefix, default reconstruct.mk) and
# SLURM_WRITER_RC (its own steps' exit status: not 0 without a failed chunk is a failure too).
import json
import os
import subprocess
import sys

sub, state, summary, array, line = sys.argv[1:]
name = os.environ.get("SLURM_PIPELINE_NAME", "reconstruct.mk")
writer_rc = os.environ.get("SLURM_WRITER_RC", "0")
chunks_file = os.path.join(sub, "chunks")
chunks = open(chunks_file).read().split()
listed = os.path.getmtime(chunks_file)


def job_state(job):
    """JobState and ExitCode as the controller still knows them (MinJobAge), else ''."""
    try:
        out = subprocess.run(["scontrol", "-o", "show", "job", job], capture_output=True,
                             text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return ""
    fields = dict(w.split("=", 1) for w in out.split() if "=" in w)
    s = fields.get("JobState", "")
    if s and "ExitCode" in fields:
        s += " (exit " + fields["ExitCode"] + ")"
    return s


failed = []
for i, c in enumerate(chunks, 1):
    done = os.path.join(state, c + ".done")
    errs = os.path.join(state, c + ".failed")
    if os.path.exists(done) and os.path.getmtime(done) >= listed and not os.path.exists(errs):
        continue
    job = "%s_%d" % (array, i)
    log = os.path.join(sub, "chunk-%d.log" % i)
    try:
        tail = open(log, errors="replace").read().splitlines()[-20:]
    except OSError:
        tail = ["(no log: the task did not start)"]
    errors = open(errs, errors="replace").read().splitlines() if os.path.exists(errs) else []
    failed.append({"chunk": c, "job_id": job, "state": job_state(job), "log": log,
                   "log_tail": "\n".join(tail), "errors": errors})

j = None
no_json = summary == "-"
if not no_json:
    try:
        j = json.load(open(summary))
    except (OSError, ValueError) as e:
        line += " (summary.json not written: %s)" % e
if j is not None:
    j["cluster"] = {"scheduler": "slurm", "submission": sub, "array_job": array or None,
                    "summary_job": os.environ.get("SLURM_JOB_ID"),
                    "chunks_submitted": len(chunks), "failed_chunks": failed}
    tmp = os.path.join(os.path.dirname(summary), ".summary.json.tmp-slurm")
    with open(tmp, "w") as f:
        json.dump(j, f, indent=2)
        f.write("\n")
    os.replace(tmp, summary)

report = [name + ": " + line]
for f in failed:
    report.append(name + ": error: chunk %s failed: SLURM job %s, %s, log %s; its tail:"
                  % (f["chunk"], f["job_id"], f["state"] or "state unknown", f["log"]))
    report += ["  | " + t for t in f["log_tail"].splitlines()]
if failed:
    report.append(name + ": errors in %d chunk(s), listed above%s; submit again "
                  "to redo them" % (len(failed), "" if no_json else " and in " + summary))
writer_failed = writer_rc != "0" and not failed
if writer_failed:
    report.append(name + ": error: the job %s failed (exit %s) with no failed chunk; its log: %s"
                  % (os.environ.get("SLURM_JOB_ID"), writer_rc, os.environ.get("SLURM_WRITER_LOG", "")))
with open(os.path.join(sub, "report"), "w") as f:
    f.write("\n".join(report) + "\n")
with open(os.path.join(sub, "status"), "w") as f:
    f.write("1\n" if failed or writer_failed or (j is None and not no_json) else "0\n")
print("\n".join(report))
