"""deploy/README.md's "Two hosts over TLS, end to end", run on two network namespaces.

The coordinator host and the worker host are the two namespaces of the `namespaces`
fixture (tests/e2e/conftest.py: a veth pair, addresses of their own, no route out), each
with its own root directory standing in for its disk. The walkthrough's commands are
taken from the README itself (a missing one fails the test) and run with these changes
only, because a test owns neither /etc, nor a `locoman` user, nor a DNS name:

- `/etc/locoman/`, `/var/lib/locoman/`, `/root/`, `/tmp/` live under the host's root,
  and after a config file is installed its `/etc/locoman/` paths are rewritten the same
  way (the one step the README does not have);
- `sudo -u locoman`, `chown locoman:locoman`, `-o locoman -g locoman` are dropped (root);
- `scp coord.example:` is a copy from the coordinator host's root;
- the README's 10.0.0.10 is the coordinator namespace's address, which the workers also
  connect to instead of the name coord.example (the certificate holds both). The port is
  the README's 7447: the namespaces are the test's own, so it is free.

Workers add `--count 1 --solver sleep:S` to the README's command: one worker makes the
search order deterministic, and a slow fake solver lets the run be killed mid-way.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import time
from pathlib import Path

from locoman.coordinator import store
from tests.e2e.cluster import (
    LOCOMAN,
    Proc,
    invariants,
    kill_netns,
    locoman,
    need,
    netns_pids,
    progress,
    read,
    wait_until,
)

REPO = Path(__file__).resolve().parents[2]
README = REPO / "deploy" / "README.md"
ITERATIONS, SEED = 20, 7
SOLVER_S = 0.5  # [s] per job of the sleep solver
SOLVER = f"sleep:{SOLVER_S}"


def readme_commands() -> list[str]:
    """Every command of the README's sh blocks: continuation lines joined, comments off."""
    commands = []
    for block in re.findall(r"```sh\n(.*?)```", README.read_text(), re.S):
        for line in block.replace("\\\n", " ").splitlines():
            line = re.sub(r"(^|\s+)#\s.*$", "", line).strip()
            if line:
                commands.append(re.sub(r"\s+", " ", line))
    return commands


def readme(start: str) -> str:
    """The README's one command that starts with ``start``."""
    found = [c for c in readme_commands() if c.startswith(start)]
    assert len(found) == 1, f"deploy/README.md: {len(found)} commands start with {start!r}"
    return found[0]


class Host:
    """One machine of the walkthrough: a network namespace, a root directory, and a host
    name of its own (its processes run in their own UTS namespace)."""

    def __init__(self, ns: str, root: Path, coordinator: Host | None, address: str):
        self.ns, self.root, self.address, self.name = ns, root, address, root.name
        self.coordinator_root = (coordinator or self).root
        for d in ("etc", "root", "tmp", "var/lib"):
            (root / d).mkdir(parents=True, exist_ok=True)

    def command(self, text: str) -> str:
        """A README command as it runs on this host (the module docstring's changes)."""
        text = re.sub(r"^sudo -u locoman ", "", text)
        text = re.sub(r"chown locoman:locoman \S+( && )?", "", text)
        text = text.replace(" -o locoman -g locoman", "")
        text = text.replace("scp coord.example:/", "cp @COORD@/")
        text = text.replace("<the worker password from step 2>", "$pw")
        text = text.replace("10.0.0.10", self.address)
        text = text.replace("coord.example:7447", f"{self.address}:7447")
        text = text.replace("/opt/locoman/", "@REPO@/")
        text = re.sub(
            r"(?<![\w.@-])(/(?:etc/locoman|var/lib/locoman|root|tmp))(?=[/\s]|$)",
            lambda m: f"{self.root}{m.group(1)}",
            text,
        )
        return text.replace("@COORD@", str(self.coordinator_root)).replace("@REPO@", str(REPO))

    def run(self, *readme_starts: str, env: dict | None = None) -> str:
        """The README's commands run by sh in the repository (as after `cd /opt/locoman`)
        on this host; their stdout."""
        script = "\n".join(self.command(readme(s)) for s in readme_starts)
        out = subprocess.run(
            ["sh", "-euc", script],
            cwd=REPO,
            capture_output=True,
            text=True,
            env={**os.environ, **(env or {})},
            timeout=60,
        )
        assert out.returncode == 0, f"{script}\n{out.stderr}"
        return out.stdout

    def installed_config(self, name: str) -> None:
        """The test's own step: the config's /etc/locoman/ paths point under this root."""
        path = self.root / "etc" / "locoman" / name
        path.write_text(path.read_text().replace("/etc/locoman/", f"{self.root}/etc/locoman/"))

    def locoman(self, start: str, *extra: str) -> Proc:
        """The README's `locoman …` command starting with ``start``, in this namespace."""
        args = shlex.split(self.command(readme(start)).split(";")[0])
        assert args[0] == "locoman", args
        prefix = ("ip", "netns", "exec", self.ns, "unshare", "--uts")
        prefix += ("sh", "-c", 'hostname "$0" && exec "$@"', self.name)
        return Proc(*args[1:], *extra, prefix=prefix)


def _deploy(namespaces, tmp_path) -> tuple[Host, Host]:
    """Steps 2 and 4 of the walkthrough (and step 1's directories): certificates,
    password, configs on the coordinator host; the CA and the password on the worker host."""
    ns_coord, ns_worker, address = namespaces
    coord = Host(ns_coord, tmp_path / "coord.example", None, address)
    worker = Host(ns_worker, tmp_path / "worker1.example", coord, address)
    for host in (coord, worker):
        host.run("install -d -m 755 /etc/locoman /etc/locoman/tls")
    out = coord.run(
        "deploy/make-certs.sh /etc/locoman/tls",
        "mv /etc/locoman/tls/ca.key",
        "pw=$(openssl rand -hex 16)",
        "printf 'worker:%s\\n' \"$pw\"",
        "chown locoman:locoman /etc/locoman/zenoh-users.txt",
        'echo "worker password: $pw"',
        "install -m 644 deploy/zenoh/router.json5",
        "install -d -o locoman -g locoman -m 755 /var/lib/locoman",
    )
    coord.installed_config("router.json5")
    password = re.search(r"worker password: (\w+)", out).group(1)
    assert not (coord.root / "etc/locoman/tls/ca.key").exists()
    assert (coord.root / "etc/locoman/zenoh-users.txt").stat().st_mode & 0o777 == 0o600
    worker.run(
        "scp coord.example:/etc/locoman/tls/ca.pem",
        "install -m 600 -o locoman -g locoman /opt/locoman/deploy/zenoh/worker.json5",
        'sed -i "s/CHANGE-ME/',
        env={"pw": password},
    )
    worker.installed_config("worker.json5")
    assert f'password: "{password}"' in (worker.root / "etc/locoman/worker.json5").read_text()
    assert sorted(p.name for p in (worker.root / "etc/locoman/tls").iterdir()) == ["ca.pem"]
    return coord, worker


def _door_is_locked(worker: Host) -> None:
    """Step 6 from the worker host: the CA but no password, and plain TCP, exit 2."""
    worker.run("grep -v -e 'user:' -e 'password:' /etc/locoman/worker.json5")
    tries = [
        worker.locoman("locoman worker --count 1 --connect tls/"),
        worker.locoman("locoman worker --count 1 --connect tcp/"),
    ]
    for attempt in tries:
        assert attempt.p.wait(timeout=60) == 2, attempt.stderr
        assert "gave up connecting" in attempt.stderr, attempt.stderr


def _kill_mid_run(worker: Host, db: str, run_id: int) -> int:
    """Wait until 40-70 % of the iterations are done and the worker is in the middle of
    a job's sleep, then SIGKILL every process of the worker host; the job's id."""
    low, high = 0.4 * ITERATIONS, 0.7 * ITERATIONS
    pids = netns_pids(worker.ns)  # the pool and its worker: listed now, killed at once
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        at = progress(db, run_id)
        assert at["iterations"] <= high, f"window missed: {at}"
        leased = [
            j
            for j in read(db, lambda conn: store.active_jobs(conn, run_id))
            if j.status == "leased"
        ]
        age = time.time() - leased[0].leased_at if leased else -1.0
        if at["iterations"] >= low and 0.05 <= age <= 0.5 * SOLVER_S:
            for pid in pids:
                os.kill(pid, signal.SIGKILL)
            kill_netns(worker.ns)  # and anything else the host ran
            return leased[0].id
        time.sleep(0.02)
    raise AssertionError("the run never reached 40 % of its iterations")


def _job(db: str, job_id: int) -> store.JobRow:
    return read(db, lambda conn: store.get_job(conn, job_id))


def _jobs(db: str, run_id: int) -> list[dict]:
    sql = f"SELECT id, kind, prefix, status, attempts FROM jobs WHERE run_id = {run_id} ORDER BY id"
    out = locoman("query", sql, "--db", db, "--json")
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def _tree(db: str, run_id: int) -> list[tuple]:
    rows = invariants(db, run_id)
    return [(r["prefix"], r["status"], r["visits"], r["cost_sum"]) for r in rows]


def _one_host_run(tmp_path) -> subprocess.Popen:
    """`locoman run` of the same scenario, seed, solver and budget with one worker, on
    loopback in this namespace (its own session: it is stopped as a group)."""
    args = ["run", "scenario1", "--iterations", str(ITERATIONS), "--seed", str(SEED)]
    args += ["--workers", "1", "--solver", SOLVER, "--db", str(tmp_path / "one-host.db")]
    with open(tmp_path / "one-host.json", "w") as out, open(tmp_path / "one-host.err", "w") as err:
        return subprocess.Popen(
            [LOCOMAN, *args, "--json"], stdout=out, stderr=err, start_new_session=True
        )


def _wait_group(p: subprocess.Popen, timeout: float) -> int:
    """``p``'s exit code; after ``timeout`` [s] its whole process group is SIGKILLed."""
    try:
        return p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        return -9
    finally:
        try:
            os.killpg(p.pid, signal.SIGKILL)  # whatever it left behind
        except ProcessLookupError:
            pass
        p.wait()


def test_two_hosts_over_tls_survive_a_worker_host_kill(namespaces, tmp_path):
    """The README's TLS walkthrough on two namespaces: the door is locked to a worker
    without the password or TLS; a scenario-1 run whose worker host is SIGKILLed mid-way
    and restarted loses nothing (the killed job retried once) and builds the very tree of
    a one-host run on loopback with the same seed, solver and one worker."""
    for tool in ("openssl", "unshare"):
        need(shutil.which(tool) is not None, f"`{tool}` is not installed")
    reference = _one_host_run(tmp_path)
    workers: list[Proc] = []
    coordinator = None
    try:
        coord, worker = _deploy(namespaces, tmp_path)
        db = str(coord.root / "var/lib/locoman/locoman.db")
        coordinator = coord.locoman("sudo -u locoman locoman coordinator")
        coordinator.wait_line(
            rf"coordinator \w+: db sqlite:///{re.escape(db)}, listening on "
            r"tls/0\.0\.0\.0:7447, cluster default"
        )
        _door_is_locked(worker)
        assert "joined" not in coordinator.stderr, coordinator.stderr

        start = "sudo -u locoman locoman worker --connect tls/"
        workers.append(worker.locoman(start, "--count", "1", "--solver", SOLVER))
        workers[0].wait_line(r"connected to tls/")
        out = locoman(
            "submit", "scenario1", "--iterations", str(ITERATIONS), "--seed", str(SEED), "--db", db
        )
        assert out.returncode == 0, out.stderr
        run_id = int(out.stdout)
        job_id = _kill_mid_run(worker, db, run_id)
        assert workers[0].p.wait(timeout=10) == -9
        lost = coordinator.wait_line(r"worker \S+ \(any\) left after \d+ jobs", timeout=30)
        assert f"its job {job_id} goes back to the queue" in lost, lost
        wait_until(lambda: _job(db, job_id).status == "queued", 10, f"job {job_id} requeued")
        requeued = _job(db, job_id)
        assert (requeued.attempts, requeued.worker) == (1, None), requeued
        assert "disappeared (liveliness lost)" in requeued.error, requeued
        assert netns_pids(worker.ns) == []

        workers.append(worker.locoman(start, "--count", "1", "--solver", SOLVER))
        wait_until(lambda: progress(db, run_id)["status"] != "running", 90, "run ended")
        live = json.loads(locoman("workers", "--db", db, "--json").stdout)
        assert [(w["status"], w["host"]) for w in live] == [("live", worker.name)], live
    except BaseException:
        reference.send_signal(signal.SIGINT)  # Ctrl-C stops its coordinator and workers
        _wait_group(reference, 20)
        raise
    finally:
        stopped = [p.stop() for p in workers]
        coordinator_rc = coordinator.stop() if coordinator is not None else None
        reference_rc = _wait_group(reference, 120)
    assert coordinator_rc == 0, coordinator.stderr
    assert stopped == [-9, 0], "\n".join(p.stderr for p in workers)
    assert coordinator.stderr.count(") joined") == 2, coordinator.stderr
    assert reference_rc == 0, (tmp_path / "one-host.err").read_text()
    one_host = json.loads((tmp_path / "one-host.json").read_text())
    assert (one_host["status"], one_host["iterations"]) == ("done", ITERATIONS), one_host
    one_host_db = str(tmp_path / "one-host.db")

    final = progress(db, run_id)
    assert (final["status"], final["iterations"]) == ("done", ITERATIONS), final
    assert final["jobs_failed"] == 0 and final["expansions_failed"] == 0, final
    jobs = _jobs(db, run_id)
    killed = next(j for j in jobs if j["id"] == job_id)
    assert (killed["status"], killed["attempts"]) == ("done", 2), killed
    assert all(j["attempts"] == 1 for j in jobs if j["id"] != job_id), jobs
    assert _tree(db, run_id) == _tree(one_host_db, one_host["run_id"])
    reference_jobs = _jobs(one_host_db, one_host["run_id"])
    assert [(j["kind"], j["prefix"], j["status"]) for j in jobs] == [
        (j["kind"], j["prefix"], j["status"]) for j in reference_jobs
    ]
