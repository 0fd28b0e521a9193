"""Campaigns: Dask and the process pool give the same tasks.csv; a stopped campaign resumes."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from ssvplan import bench, executors
from ssvplan.bench import run_suite

# Wall-clock columns: they differ from run to run whatever the executor.
WALL_CLOCK = {"step_us_mean", "step_us_p99", "step_us_max", "coord_compute_ms_mean", "coord_compute_ms_max"}
COUNT, SEED = 6, 11


def _rows(path: Path):
    with path.open() as f:
        return [{k: v for k, v in row.items() if k not in WALL_CLOCK} for row in csv.DictReader(f)]


@pytest.fixture(scope="module")
def pool_rows(tmp_path_factory):
    out = tmp_path_factory.mktemp("pool")
    run_suite("kr6r700sixx", "paper", COUNT, SEED, out, jobs=2, progress=False)
    return _rows(out / "tasks.csv")


def test_dask_local_cluster_matches_the_process_pool(pool_rows, tmp_path):
    run_suite("kr6r700sixx", "paper", COUNT, SEED, tmp_path, jobs=2, progress=False, executor="dask")
    dask_rows = _rows(tmp_path / "tasks.csv")
    assert len(pool_rows) == COUNT * 4
    assert [(r["task"], r["mode"]) for r in pool_rows] == sorted(
        {(r["task"], r["mode"]) for r in pool_rows}, key=lambda tm: (int(tm[0]), bench.MODES.index(tm[1])))
    assert dask_rows == pool_rows  # row for row, every column but the wall-clock step times
    assert (tmp_path / "report.md").stat().st_size > 0


def test_local_cluster_listens_on_loopback_only():
    import os

    import psutil
    from distributed import Client

    with executors.local_cluster(2) as cluster, Client(cluster) as client:
        addresses = [cluster.scheduler_address, *client.scheduler_info()["workers"]]
        # Every listening socket of this process (scheduler), the workers and their nannies.
        workers = [psutil.Process(pid) for pid in client.run(os.getpid).values()]
        processes = [psutil.Process(), *workers, *(w.parent() for w in workers)]
        listening = [c.laddr for p in processes for c in p.net_connections(kind="inet")
                     if c.status == psutil.CONN_LISTEN]
    assert len(addresses) == 3 and all(a.startswith("tcp://127.0.0.1:") for a in addresses), addresses
    assert len(listening) >= 5 and all(ip == "127.0.0.1" for ip, _ in listening), listening


class _Stop(Exception):
    pass


def test_a_stopped_campaign_resumes(pool_rows, tmp_path, monkeypatch):
    original = bench._run_task
    ran = []

    def stops_after_three(args):
        if len(ran) == 3:
            raise _Stop()
        ran.append(args[2]["index"])
        return original(args)

    monkeypatch.setattr(bench, "_run_task", stops_after_three)
    with pytest.raises(_Stop):
        run_suite("kr6r700sixx", "paper", COUNT, SEED, tmp_path, jobs=1, progress=False)
    # What finished is on disk (streamed), the rest is not.
    with (tmp_path / "tasks.csv").open() as f:
        kept = list(csv.DictReader(f))
    assert sorted({int(r["task"]) for r in kept}) == ran == [0, 1, 2] and len(kept) == 3 * 4
    # A line cut short by the stop is dropped on resume.
    with (tmp_path / "tasks.csv").open("a") as f:
        f.write("3,ssv,False,Fal")
    ran.clear()
    monkeypatch.setattr(bench, "_run_task", lambda args: ran.append(args[2]["index"]) or original(args))
    run_suite("kr6r700sixx", "paper", COUNT, SEED, tmp_path, jobs=1, progress=False, resume=True)
    assert ran == [3, 4, 5]
    assert _rows(tmp_path / "tasks.csv") == pool_rows


def test_resume_refuses_another_campaign(tmp_path):
    run_suite("kr6r700sixx", "paper", 1, SEED, tmp_path, jobs=1, progress=False, modes=["none"])
    with pytest.raises(ValueError, match="seed"):
        run_suite("kr6r700sixx", "paper", 1, SEED + 1, tmp_path, jobs=1, progress=False, modes=["none"],
                  resume=True)


def test_executor_errors_name_the_argument():
    with pytest.raises(ValueError, match="executor"):
        list(executors.iter_results(abs, [1], executor="spark"))
    with pytest.raises(ValueError, match="scheduler"):
        list(executors.iter_results(abs, [1], executor="process", scheduler="tcp://127.0.0.1:1"))


def test_cli_refuses_a_scheduler_without_dask_before_touching_the_campaign(tmp_path, capsys):
    from ssvplan.cli import main

    (tmp_path / "tasks.csv").write_text("kept\n")
    assert main(["bench", "tasks", "--count", "1", "--out", str(tmp_path), "--scheduler", "tcp://127.0.0.1:1",
                 "--quiet"]) == 2
    assert "scheduler: only with executor 'dask'" in capsys.readouterr().err
    assert (tmp_path / "tasks.csv").read_text() == "kept\n"


def test_resume_refuses_a_smaller_count_and_leaves_the_files(tmp_path):
    run_suite("kr6r700sixx", "paper", 2, SEED, tmp_path, jobs=1, progress=False, modes=["none"])
    before = {name: (tmp_path / name).read_bytes() for name in ("tasks.csv", "campaign.json", "report.md")}
    with pytest.raises(ValueError, match=r"--count 1 is smaller than the campaign's 2 .*may only grow"):
        run_suite("kr6r700sixx", "paper", 1, SEED, tmp_path, jobs=1, progress=False, modes=["none"], resume=True)
    assert {name: (tmp_path / name).read_bytes() for name in before} == before


FIELDS = ["task", "mode", "value"]


def test_resume_refuses_rows_without_campaign_json(tmp_path):
    path = tmp_path / "tasks.csv"
    path.write_text("task,mode,value\n0,none,1\n")
    with pytest.raises(ValueError, match=r"no campaign.json beside it.*without --resume.*restore"):
        executors.CampaignFile(path, FIELDS, {"seed": 4}, resume=True)
    assert path.read_text() == "task,mode,value\n0,none,1\n"
    assert not (tmp_path / "campaign.json").exists()


@pytest.mark.parametrize("text", ["", "task,mo", "task,mode,value\n"])
def test_resume_of_an_empty_file_or_a_cut_header_has_no_rows(tmp_path, text):
    path = tmp_path / "tasks.csv"
    path.write_text(text)
    campaign = executors.CampaignFile(path, FIELDS, {"seed": 4}, resume=True)
    campaign.close()
    assert campaign.done == set() and path.read_text().splitlines() == ["task,mode,value"]


def test_resume_refuses_other_columns(tmp_path):
    path = tmp_path / "tasks.csv"
    path.write_text("task,speed\n0,1\n")
    (tmp_path / "campaign.json").write_text('{"seed": 4}\n')
    with pytest.raises(ValueError, match=r"has columns \['task', 'speed'\]"):
        executors.CampaignFile(path, FIELDS, {"seed": 4}, resume=True)
