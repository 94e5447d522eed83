"""The README's main job: cover-demo opens and closes, planned for the example mode and
rigid, prints the table with the measured residual vibration, writes Fig. 7-9 and 10."""
from cover_sim import demo


def test_demo_prints_the_table_and_writes_the_plots(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv('ROS_DOMAIN_ID', '90')
    assert demo.main(['--out', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert 'an example: the paper gives none' in out
    rows = [line.split() for line in out.splitlines() if line.startswith(('open ', 'close '))]
    assert [r[:3] for r in rows] == [['open', 'aware', 'succeeded'],
                                     ['close', 'aware', 'succeeded'],
                                     ['open', 'rigid', 'succeeded'],
                                     ['close', 'rigid', 'succeeded']]
    for row in rows:
        assert float(row[3]) == 0.2
        assert float(row[5]) <= 0.2 and float(row[6]) <= 0.01  # deg
        residual = float(row[9])  # um, measured on cover/tip_deflection
        assert residual <= 5.0 if row[1] == 'aware' else residual > 50.0
        if row[1] == 'rigid':
            assert row[4] == '17,280'
    for name in ('open', 'close', 'open_aware', 'close_aware'):
        assert (tmp_path / f'fig7-9_{name}.png').read_bytes()[:4] == b'\x89PNG'
    assert (tmp_path / 'fig10_tip_deflection.png').read_bytes()[:4] == b'\x89PNG'
