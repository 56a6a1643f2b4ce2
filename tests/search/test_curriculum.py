import pytest

from wgripper.search.curriculum import CurriculumConfig, CurriculumState, update


def test_difficulty_climbs_to_target_from_p_zero():
    cfg = CurriculumConfig(target=1.0, gain=1.0, max_step=0.2)
    s = CurriculumState.initial(cfg)
    assert (s.d, s.p) == (0.0, 0.0)
    for _ in range(4):
        s = update(s, 0.5, cfg)
    assert s.d == pytest.approx(0.8)
    for _ in range(3):
        s = update(s, 0.5, cfg)
    assert s.d == 1.0


def test_target_success_rises_at_D_and_d_backs_off_when_missed():
    cfg = CurriculumConfig(target=1.0, p_step=0.1, max_step=0.2, gain=1.0)
    s = CurriculumState(d=1.0, p=0.3)
    s = update(s, 0.5, cfg)  # met at D: raise p, success still above the new target: stay at D
    assert s.p == pytest.approx(0.4) and s.d == 1.0
    s = update(s, 0.2, cfg)  # missed: lower d by gain * (0.2 - 0.4)
    assert s.p == pytest.approx(0.4) and s.d == pytest.approx(0.8)


def test_plain_es_keeps_d_at_target():
    cfg = CurriculumConfig(enabled=False, target=0.7)
    s = CurriculumState.initial(cfg)
    assert s.d == 0.7
    assert update(s, 0.0, cfg).d == 0.7


def test_bad_curriculum_values():
    with pytest.raises(ValueError, match="gain"):
        CurriculumConfig(gain=0)
    with pytest.raises(ValueError, match="start"):
        CurriculumConfig(start=2.0, target=1.0)


def test_unreachable_target_backs_off_at_d_zero():
    cfg = CurriculumConfig(target=1.0, p_step=0.05)
    s = CurriculumState(d=0.0, p=0.6)
    s = update(s, 0.5, cfg)
    assert s.p == pytest.approx(0.55) and s.d == 0.0


def test_a_target_that_keeps_d_below_D_is_lowered_after_patience():
    cfg = CurriculumConfig(target=1.0, p_step=0.05, max_step=0.2, gain=1.0, p_patience=3)
    s = CurriculumState(d=1.0, p=0.9)
    s = update(s, 0.8, cfg)  # missed at D: d falls, the clock starts with the next generation below D
    assert (s.d, s.p, s.below) == (pytest.approx(0.9), pytest.approx(0.9), 0)
    for below in (1, 2):  # success held at p below D: d stays, the target waits
        s = update(s, 0.9, cfg)
        assert s.below == below and s.p == pytest.approx(0.9) and s.d == pytest.approx(0.9)
    s = update(s, 0.9, cfg)  # third generation below D: the target is lowered, and d rises toward D
    assert s.p == pytest.approx(0.85) and s.below == 0 and s.d == pytest.approx(0.95)
    s = update(s, 0.9, cfg)
    assert s.d == 1.0 and s.below == 1
    s = update(s, 0.86, cfg)  # back at D and the target met: it rises again
    assert s.p == pytest.approx(0.9) and s.below == 0


def test_patience_zero_is_the_old_controller_and_the_climb_from_p_start_is_untouched():
    old = CurriculumConfig(p_patience=0)
    s = CurriculumState(d=0.7, p=0.9)
    for _ in range(20):
        s = update(s, 0.9, old)
    assert s.p == pytest.approx(0.9) and s.d == pytest.approx(0.7)
    cfg = CurriculumConfig(p_patience=2)
    s = CurriculumState.initial(cfg)
    for _ in range(4):  # the climb to D at p = p_start is below D for longer than the patience
        s = update(s, 0.1, cfg)
    assert s.p == cfg.p_start and s.d == pytest.approx(0.4)
    with pytest.raises(ValueError, match="p_patience"):
        CurriculumConfig(p_patience=-1)
    with pytest.raises(ValueError, match="p_patience"):
        CurriculumConfig(p_patience=2.5)
