"""Timestamp matching (the paper's future work): DABI's window, but in time, not in samples.

Copy ``j`` pairs frame ``i`` with the robot sample nearest ``t_frame[i] + j / f_r``. Camera jitter
and dropped frames shift nothing, and any rate ratio works, integer or not.
"""

from __future__ import annotations

import numpy as np

from dabi_exp.augment.base import Augmenter, median_period
from dabi_exp.augment.index_window import nearest_index


class Nearest(Augmenter):
    needs_integer_ratio = False

    def plans(self, robot_t: np.ndarray, frame_t: np.ndarray) -> list[np.ndarray]:
        robot_t = np.asarray(robot_t, dtype=np.float64)
        frame_t = np.asarray(frame_t, dtype=np.float64)
        ratio = self.resolve_ratio(robot_t, frame_t)
        dt = median_period(robot_t, "robot")
        lo, hi = robot_t[0] - 0.5 * dt, robot_t[-1] + 0.5 * dt
        plans = []
        for j in self.window_offsets(self.symmetric_offsets(self.n_copies(ratio)), ratio):
            target = frame_t + j * dt
            idx = nearest_index(robot_t, target)
            plans.append(np.where((target >= lo) & (target <= hi), idx, -1).astype(np.int64))
        return plans
