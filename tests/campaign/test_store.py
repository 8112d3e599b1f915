"""Rows on disk: one per trial whatever arrives twice, read back typed, a line cut short by a
kill dropped, errors dropped on resume (flown again)."""

import csv

import pyarrow.parquet as pq

from vlcli.campaign.store import COLUMNS, RowStore, read_rows


def row(trial, **figures):
    return {"trial": trial, "seed": 100 + trial, "wind_mps": 0.5 * trial, "world": "ideal",
            "landed": True, "touchdown_error_m": 0.01 * trial, "frames": 40 + trial,
            "worker": "host:1", **figures}


def test_a_trial_delivered_twice_is_written_once(tmp_path):
    store = RowStore(tmp_path)
    assert store.add(row(0)) and store.add(row(1))
    assert not store.add(row(0, touchdown_error_m=9.9))  # a retried task's second result
    store.close()
    rows = read_rows(tmp_path / "rows.csv")
    assert [r["trial"] for r in rows] == [0, 1]
    assert rows[0]["touchdown_error_m"] == 0.0 and rows[1]["frames"] == 41
    assert rows[1]["landed"] is True and rows[1]["baseline_landed"] is None
    assert isinstance(rows[1]["trial"], int) and isinstance(rows[1]["wind_mps"], float)
    table = pq.read_table(tmp_path / "rows.parquet")
    assert table.column_names == COLUMNS
    assert table.column("trial").to_pylist() == [0, 1]
    assert table.column("touchdown_error_m").to_pylist() == [0.0, 0.01]


def test_each_row_is_on_disk_as_soon_as_it_is_added(tmp_path):
    store = RowStore(tmp_path)
    store.add(row(3))
    assert [r["trial"] for r in read_rows(tmp_path / "rows.csv")] == [3]  # before close
    store.close()


def test_resume_keeps_good_rows_drops_errors_and_a_cut_line(tmp_path):
    store = RowStore(tmp_path)
    store.add(row(0))
    store.add(row(1, error="RuntimeError: boom"))
    store.add(row(2))
    store.close()
    with open(tmp_path / "rows.csv", "a") as f:
        f.write("3,103,0.1")  # the process killed mid-line
    again = RowStore(tmp_path, resume=True)
    assert sorted(again.rows) == [0, 2]
    again.add(row(1))
    again.close()
    with open(tmp_path / "rows.csv", newline="") as f:
        lines = list(csv.reader(f))
    assert lines[0] == COLUMNS and [line[0] for line in lines[1:]] == ["0", "2", "1"]
    assert all(len(line) == len(COLUMNS) for line in lines)
