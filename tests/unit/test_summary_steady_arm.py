"""The summary's steady-arm compression flag (catenary `registration = "steady_arm"`)."""

import numpy as np

from ocsim.line.summary import steady_arm_compression
from ocsim.line.summary_text import format_summary


class _Results(dict):
    """The two things `steady_arm_compression` reads: the signal by name and the time column."""

    def __init__(self, time, **signals):
        super().__init__(signals)
        self.time = np.asarray(time, float)


def test_the_flag_says_when_and_how_many_arms_were_compressed():
    t = np.arange(6) * 0.01
    res = _Results(t, **{"cat.steady_arm_compressed": np.array([0, 0, 2, 3, 1, 0])})
    flag = steady_arm_compression(res, "cat")
    assert flag == {"flag": True, "max_arms": 3, "first_time_s": 0.02, "share_of_time": 0.5}
    text = format_summary({"steady_arm_compression": flag})
    assert "COMPRESSED" in text and "up to 3 arm(s)" in text and "t = 0.02 s" in text
    calm = steady_arm_compression(_Results(t, **{"cat.steady_arm_compressed": np.zeros(6)}), "cat")
    assert calm == {"flag": False, "max_arms": 0, "first_time_s": None, "share_of_time": 0.0}
    assert "always in tension" in format_summary({"steady_arm_compression": calm})


def test_a_study_table_gets_the_share_of_samples_with_a_compressed_arm():
    from ocsim.line.study.case_folder import flatten_summary

    row = flatten_summary({"steady_arm_compression": {"flag": True, "max_arms": 2,
                                                      "first_time_s": 0.0, "share_of_time": 0.25}})
    assert row == {"steady_arm_compressed_share": 0.25}
    assert "steady_arm_compressed_share" not in flatten_summary({"sim_time_s": 1.0})
