"""The scikit-learn side of the README's localization comparison: fit KNeighborsRegressor (k = 5, uniform
weights, Euclidean) on a survey's fingerprints and predict queries, both as wide CSV (DESIGN.md's layout), a
beacon not heard counting as the floor value (-100 dBFS, as `lumisurvey localize` does). Prints, for each of
scikit-learn's algorithms, the time of fit + predict (best of 3) and the median error.

    lumisurvey simulate survey -o campus.ron --room 100x50 --beacons 200 --grid-m 0.2236 \
        --detection-dbfs -61 --queries q.csv --query-count 10000
    lumisurvey survey export campus.ron -o campus.csv
    python3 docs/sklearn_knn.py campus.csv q.csv
"""

import sys
import time

import numpy as np
from sklearn.neighbors import KNeighborsRegressor

FLOOR_DBFS = -100.0


def read_wide(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
        first = 4 if header[3] == "floor" else 3
        ids = header[first:]
        rows = [line.rstrip("\n").split(",") for line in f if line.strip()]
    xy = np.array([[float(r[0]), float(r[1])] for r in rows])
    x = np.array([[float(v) if v else FLOOR_DBFS for v in r[first:]] for r in rows])
    return ids, xy, x


def main():
    ids, train_xy, train_x = read_wide(sys.argv[1])
    qids, test_xy, test_x = read_wide(sys.argv[2])
    assert ids == qids, "the two files must have the same beacon columns"
    for algorithm in ["auto", "brute", "kd_tree", "ball_tree"]:
        best = float("inf")
        for _ in range(3):
            start = time.perf_counter()
            model = KNeighborsRegressor(n_neighbors=5, algorithm=algorithm).fit(train_x, train_xy)
            predicted = model.predict(test_x)
            best = min(best, time.perf_counter() - start)
        errors = np.hypot(*(predicted - test_xy).T)
        print(f"{algorithm}: {len(train_x)} fingerprints, {len(test_x)} queries: fit + predict {best * 1e3:.0f} ms, "
              f"median error {np.median(errors):.3f} m")


main()
