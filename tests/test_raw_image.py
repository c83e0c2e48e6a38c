"""The raw sensor_msgs/Image layout both ROS 2 paths read (the bag converter and the live node)."""

import numpy as np
import pytest

from dabi_exp.formats.raw_image import raw_image_pixels


def test_padded_rows_are_cut_and_channels_kept_in_message_order():
    h, w, step = 2, 3, 12  # 9 bytes of rgb8 per row, padded to 12
    rows = np.arange(h * step, dtype=np.uint8).reshape(h, step)
    img = raw_image_pixels(h, w, "rgb8", step, rows.tobytes())
    assert img.shape == (2, 3, 3)
    np.testing.assert_array_equal(img.reshape(h, 9), rows[:, :9])
    mono = raw_image_pixels(h, w, "mono8", 4, bytes(range(8)))
    assert mono.shape == (2, 3, 1) and mono[1, 0, 0] == 4


@pytest.mark.parametrize("encoding, step, size, message", [
    ("yuv422", 6, 12, "encoding 'yuv422' is not supported"),
    ("bgr8", 9, 17, "2x3 bgr8 needs 18 bytes, the message has 17"),
    ("bgr8", 8, 18, "step 8 is shorter than a row of 3 bgr8 pixels"),
])
def test_bad_messages_say_what_is_wrong(encoding, step, size, message):
    with pytest.raises(ValueError, match=message):
        raw_image_pixels(2, 3, encoding, step, bytes(size))
