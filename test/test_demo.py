"""The README's main job: cover-demo opens and closes, prints the table, writes Fig. 7-9."""
from cover_sim import demo


def test_demo_prints_the_table_and_writes_the_plots(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv('ROS_DOMAIN_ID', '90')
    assert demo.main(['--out', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines() if line.startswith(('open ', 'close '))]
    assert [r[:2] for r in rows] == [['open', 'succeeded'], ['close', 'succeeded']]
    for row in rows:
        assert float(row[2]) == 0.2 and row[3] == '17,280'
        assert float(row[4]) <= 0.2 and float(row[5]) <= 0.01  # deg
    for name in ('open', 'close'):
        assert (tmp_path / f'fig7-9_{name}.png').read_bytes()[:4] == b'\x89PNG'
