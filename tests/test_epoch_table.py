"""docs/epoch_table.py: a training log's epochs as docs/experiments.md's table."""

import importlib.util
from pathlib import Path

import pytest

spec = importlib.util.spec_from_file_location("epoch_table", Path(__file__).parents[1] / "docs" / "epoch_table.py")
epoch_table = importlib.util.module_from_spec(spec)
spec.loader.exec_module(epoch_table)

LOG = ("loading val: 100%|#####| 108/108\n"
       "epoch 1/2:  50%|##  | 182/364 [01:00<01:00, mse=0.1]\r"
       "epoch   1  loss 1.59069 (mse 0.12329 cont 0.1372 var 0.5407 vel 0.6996 adv 0.7525 critic 0.1313)  val 1.38457 "
       "val_mse 0.09006  clips: fgd 3.663 accel/GT 0.58 semantic 0.230  152 samples/s  * best\n"
       "epoch 2/2:  99%|### | 360/364\r"
       "epoch   2  loss 1.26776 (mse 0.0801 cont 0.13 var 0.46 vel 0.57 adv 0.7312 critic 0.1249)  val 1.06105 "
       "val_mse 0.07262  clips: fgd 3.114 accel/GT 0.73 semantic 0.405  100 samples/s  * best\n"
       "kept epoch 2\n")


def test_a_logs_epochs_become_the_experiments_table():
    figures = epoch_table.epochs(LOG)
    assert sorted(figures) == [1, 2] and figures[2]["fgd"] == 3.114 and figures[1]["critic"] == 0.1313
    assert epoch_table.markdown(figures).splitlines() == [
        "| epoch | 1 | 2 |", "| --- | --- | --- |", "| val MSE | 0.090 | 0.073 |", "| clips: FGD | 3.66 | 3.11 |",
        "| clips: accel/GT | 0.58 | 0.73 |", "| clips: semantic | 0.230 | 0.405 |",
        "| adversarial term | 0.75 | 0.73 |", "| critic loss | 0.13 | 0.12 |"]
    assert epoch_table.markdown(figures, 2, 2).splitlines()[0] == "| epoch | 2 |"
    # a run without a critic has no critic rows
    plain = epoch_table.epochs(LOG.replace(" adv 0.7525 critic 0.1313", "").replace(" adv 0.7312 critic 0.1249", ""))
    assert [line.split(" |")[0] for line in epoch_table.markdown(plain).splitlines()][-1] == "| clips: semantic"
    with pytest.raises(SystemExit, match="no epoch lines in that range"):
        epoch_table.markdown(figures, 5, 9)
