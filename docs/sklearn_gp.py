"""The README's Gaussian-process comparison: the same light-field scan fit by `lumisurvey gp fit` and by
scikit-learn's GaussianProcessRegressor (squared-exponential kernel with one length scale per axis, a white
noise term, the data's mean, n_restarts_optimizer = 3: the same model and the same number of starts), each on
the same 4 of every 5 readings, scored on the fifth. Prints each one's fit time (scikit-learn's in-process, and
lumisurvey's whole process), fitted parameters and held-out RMSE.

    lumisurvey simulate light-field -o scan.ron --points 1736 --seed 1
    lumisurvey survey export scan.ron -o scan.csv
    python3 docs/sklearn_gp.py scan.csv [path/to/lumisurvey]

(1736 readings: 1389, the paper's number, to fit, and 347 held out.)
"""

import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel


def read_scan(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
        first = 4 if header[3] == "floor" else 3
        rows = [line.rstrip("\n").split(",") for line in f if line.strip()]
    return header, rows, first


def main():
    scan, lumisurvey = sys.argv[1], (sys.argv[2] if len(sys.argv) > 2 else "lumisurvey")
    header, rows, first = read_scan(scan)
    train = [r for i, r in enumerate(rows) if i % 5 != 4]
    test = [r for i, r in enumerate(rows) if i % 5 == 4]
    xyz = lambda rs: np.array([[float(v) for v in r[:3]] for r in rs])
    db = lambda rs: np.array([float(r[first]) for r in rs])
    x_train, y_train, x_test, y_test = xyz(train), db(train), xyz(test), db(test)
    print(f"{len(train)} readings to fit, {len(test)} held out")

    kernel = ConstantKernel(1.0, (1e-3, 1e4)) * RBF([1.0, 1.0, 1.0], (1e-3, 1e3)) + WhiteKernel(0.1, (1e-8, 1e2))
    gpr = GaussianProcessRegressor(kernel=kernel, n_restarts_optimizer=3, normalize_y=False, random_state=1)
    y_mean = y_train.mean()
    start = time.perf_counter()
    gpr.fit(x_train, y_train - y_mean)
    fit_s = time.perf_counter() - start
    rmse = np.sqrt(np.mean((gpr.predict(x_test) + y_mean - y_test) ** 2))
    print(f"scikit-learn: fit {fit_s:.1f} s, held-out RMSE {rmse:.3f} dB, kernel {gpr.kernel_}")

    with tempfile.TemporaryDirectory() as d:
        def write(name, rs, cols):
            path = os.path.join(d, name)
            with open(path, "w") as f:
                f.write(",".join(header[:cols]) + "\n")
                for r in rs:
                    f.write(",".join(r[:cols]) + "\n")
            return path

        train_csv = write("train.csv", train, len(header))
        test_csv = write("test.csv", test, 3)
        survey = os.path.join(d, "train.ron")
        subprocess.run([lumisurvey, "survey", "import", train_csv, "-o", survey], check=True, capture_output=True)
        start = time.perf_counter()
        fit = subprocess.run([lumisurvey, "gp", "fit", "--survey", survey, "--ard", "--restarts", "3", "--json"],
                             check=True, capture_output=True, text=True)
        process_s = time.perf_counter() - start
        out = os.path.join(d, "out.csv")
        models = os.path.join(d, "train.models.ron")
        subprocess.run([lumisurvey, "gp", "predict", "--models", models, "--points", test_csv, "-o", out], check=True,
                       capture_output=True)
        with open(out) as f:
            f.readline()
            predicted = np.array([float(line.split(",")[3]) for line in f if line.strip()])
        rmse = np.sqrt(np.mean((predicted - y_test) ** 2))
        print(f"lumisurvey: fit {process_s:.2f} s (the whole process), held-out RMSE {rmse:.3f} dB, {fit.stdout.strip()}")


if __name__ == "__main__":
    main()
