"""python -m dabi_exp.view: the pairing picture of a recording, and its errors."""

import matplotlib.image as mpimg

from dabi_exp.view import main


def test_view_writes_a_png_per_augmenter(synthetic_root, tmp_path, capsys):
    for aug in ("dabi", "downsample", "nearest"):
        out = tmp_path / f"{aug}.png"
        assert main([str(synthetic_root), "--augment", aug, "--episode", "1", "--out", str(out)]) == 0
        img = mpimg.imread(out)
        assert img.shape[0] > 400 and img.shape[1] > 800
    assert main([str(synthetic_root), "--window", "copies=4", "--window", "stride=2"]) == 0
    assert (synthetic_root / "pairing_dabi.png").is_file()


def test_view_errors_name_the_problem(synthetic_root, capsys):
    assert main([str(synthetic_root), "--augment", "nope"]) == 2
    assert "--augment=nope: no such augmenter config" in capsys.readouterr().err
    assert main([str(synthetic_root), "--episode", "7"]) == 2
    assert "no episode '7' (2 episodes)" in capsys.readouterr().err
    assert main([str(synthetic_root), "--window", "copeis=3"]) == 2
    assert "unknown key 'copeis'" in capsys.readouterr().err
    assert main([str(synthetic_root), "--camera", "wrist"]) == 2
    assert "camera 'wrist' is not in the recording" in capsys.readouterr().err
