"""tests/slow_tests.py: every entry names a test file or a test that exists (a typo would leave a slow
test in `make test` without a word), and is_slow reads an entry for every parametrization."""
from pathlib import Path

import slow_tests

TESTS = Path(__file__).resolve().parent


def test_every_entry_names_an_existing_file_or_test():
    missing = []
    for key in slow_tests.SLOW:
        file, _, test = key.partition("::")
        path = TESTS / file
        if not path.is_file() or (test and f"def {test}(" not in path.read_text()):
            missing.append(key)
    assert missing == [], f"tests/slow_tests.py names what does not exist: {missing}"
    assert all(why.strip() for why in slow_tests.SLOW.values())


def test_is_slow_by_file_and_by_test():
    assert slow_tests.is_slow("tests/test_fuzz_c.py::test_seed_replays_clean[adaptive-atol-1e300-double]")
    assert slow_tests.is_slow("tests/test_api_control.py::test_a_users_own_law_from_a_spec")
    assert slow_tests.is_slow("tests/test_c_adaptive.py::test_adaptive_loop_under_the_sanitizers[paper-0-0-dopri5]")
    assert not slow_tests.is_slow("tests/test_api_control.py::test_a_users_own_law_from_a_spec_twice")
    assert not slow_tests.is_slow("tests/test_h21_tests_slow_table.py::test_is_slow_by_file_and_by_test")
