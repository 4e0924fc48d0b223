"""The engine works with the interpreter lock released: other Python
threads run while a network trains."""

import threading
import time

import numpy as np

import affcore


def test_other_threads_run_while_a_network_trains():
    X = np.random.default_rng(1).normal(size=(20000, 16))
    model = affcore.GWR(activation_threshold=0.99, epochs=3, n_jobs=1)
    worker = threading.Thread(target=model.fit, args=(X,))
    ticks = []
    start = time.perf_counter()
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
    took = time.perf_counter() - start
    assert hasattr(model, "network_")
    # Held for the whole fit, the lock would stop this loop for about as
    # long as the fit takes; released, the loop waits at most a few switch
    # intervals (5 ms each) at a time.
    longest = max(np.diff([start, *ticks]), default=took)
    assert took > 0.2, f"the fit took {took:.3f} s: too short to tell"
    assert longest < took / 3, f"the loop stalled {longest:.3f} s of a {took:.3f} s fit"


def test_results_do_not_depend_on_the_thread_count():
    X = np.random.default_rng(2).normal(size=(3000, 4))
    one = affcore.GWR(epochs=2, n_jobs=1).fit(X)
    two = affcore.GWR(epochs=2, n_jobs=2).fit(X)
    assert one.network_ == two.network_
    np.testing.assert_array_equal(one.kneighbors(X, 3)[1], two.kneighbors(X, 3)[1])
