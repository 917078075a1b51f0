"""Unit conversions used on the ROS API (topics are SI, REP 103; parameters carry ``_kpa``)."""

PA_PER_KPA = 1e3
