# SPDX-License-Identifier: Apache-2.0
"""The results store: every fit of a batch in one SQLite file (schema below, documented).

One row per (bag, model, delay, options) job, written as soon as the fit finishes, so an
interrupted batch of thousands of fits resumes where it stopped: a job whose ``job_key``
is present is not run again. Failed jobs (corrupt bag, missing topic, too short, crashed
worker) are rows too, with ``status = 'error'`` and the reason in ``message``.

Table ``fits``:

=====================  =======  ===============================================================
column                 type     meaning
=====================  =======  ===============================================================
job_key                TEXT     unique: sha256 of bag fingerprint, model, delay(s), options
bag_path               TEXT     the bag directory
bag_fingerprint        TEXT     sha256 of the bag's storage files (names, sizes, every byte)
session, subject       TEXT     from the trial metadata
track, trial_index     INTEGER
speed_mps, width_m     REAL     trial speed U and lane width W
road_seed              INTEGER
steering               TEXT     human | virtual
truth_json             TEXT     the virtual driver's true parameters (JSON), else NULL
model                  TEXT     G_I ... G_VIII
delay_s                REAL     tau' of this fit
delay_mode             TEXT     fixed | sweep | search
noise_order            TEXT     e.g. 2/2, aic
status                 TEXT     ok | flagged | error
q_y, q_theta           REAL     identified weights [1/m^2], [1/rad^2]
nms_freq_hz            REAL     identified omega_n [Hz] (NMS models), else NULL
nms_damping            REAL     identified xi (G_VI, G_VIII), else NULL
se_q_y, se_q_theta,    REAL     Gauss-Newton standard errors (see FitResult)
se_nms_freq_hz,
se_nms_damping
xi_upsilon_deg         REAL     RMS prediction error Xi(upsilon) [deg]
xi_eps_deg             REAL     RMS weighted prediction error Xi(eps) [deg]
vaf_percent            REAL     variance accounted for [%]
ljung_box_pvalue       REAL     whiteness of eps
iterations, n_evals    INTEGER
converged              INTEGER  0/1
wall_time_s            REAL
noise_ar_json,         TEXT     noise model A(q), C(q) coefficients (JSON lists)
noise_ma_json
flags                  TEXT     comma-separated FitResult flags
message                TEXT     how the fit ended, or the error
n_samples              INTEGER  samples in the cost window
fixed_json             TEXT     values held fixed (NMS, N_d)
options_json           TEXT     the FitOptions used
created_utc            TEXT     ISO time the row was written
software               TEXT     driver_sim version and git revision
covariance_json        TEXT     the fit's whole parameter covariance, natural units (JSON:
                                name -> name -> value; FitResult.covariance)
diagnostics_json       TEXT     residual diagnostics: ACF of eps, its cross-correlation with
                                the inputs, the 99 % bound (JSON; ResidualDiagnostics)
=====================  =======  ===============================================================

The last two columns came later (`ADDED_COLUMNS`): a store written before them is read as
it is (they are NULL) and gets them when it is opened for writing.

`export_csv` adds, for virtual drivers (a truth) fitted with their own model,
``truth_<name>`` and ``bias_<name>_percent`` = 100 (estimate - truth) / truth for each
identified parameter (empty for another model), and ``corr_q_y_q_theta``.
"""

from __future__ import annotations

import csv
import json
import sqlite3
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from driver_sim.errors import ConfigError

__all__ = ['COLUMNS', 'ResultsStore']

COLUMNS: tuple[tuple[str, str], ...] = (
    ('job_key', 'TEXT UNIQUE NOT NULL'), ('bag_path', 'TEXT'), ('bag_fingerprint', 'TEXT'),
    ('session', 'TEXT'), ('subject', 'TEXT'), ('track', 'INTEGER'), ('trial_index', 'INTEGER'),
    ('speed_mps', 'REAL'), ('width_m', 'REAL'), ('road_seed', 'INTEGER'), ('steering', 'TEXT'),
    ('truth_json', 'TEXT'), ('model', 'TEXT'), ('delay_s', 'REAL'), ('delay_mode', 'TEXT'),
    ('noise_order', 'TEXT'), ('status', 'TEXT'), ('q_y', 'REAL'), ('q_theta', 'REAL'),
    ('nms_freq_hz', 'REAL'), ('nms_damping', 'REAL'), ('se_q_y', 'REAL'),
    ('se_q_theta', 'REAL'), ('se_nms_freq_hz', 'REAL'), ('se_nms_damping', 'REAL'),
    ('xi_upsilon_deg', 'REAL'), ('xi_eps_deg', 'REAL'), ('vaf_percent', 'REAL'),
    ('ljung_box_pvalue', 'REAL'), ('iterations', 'INTEGER'), ('n_evals', 'INTEGER'),
    ('converged', 'INTEGER'), ('wall_time_s', 'REAL'), ('noise_ar_json', 'TEXT'),
    ('noise_ma_json', 'TEXT'), ('flags', 'TEXT'), ('message', 'TEXT'),
    ('n_samples', 'INTEGER'), ('fixed_json', 'TEXT'), ('options_json', 'TEXT'),
    ('created_utc', 'TEXT'), ('software', 'TEXT'), ('covariance_json', 'TEXT'),
    ('diagnostics_json', 'TEXT'),
)
#: Columns newer stores have and older ones may lack (added on open for writing).
ADDED_COLUMNS = ('covariance_json', 'diagnostics_json')
_NAMES = tuple(c for c, _ in COLUMNS)
#: Identified parameters with truth and bias columns in the CSV export.
_PARAMETERS = ('q_y', 'q_theta', 'nms_freq_hz', 'nms_damping')


class ResultsStore:
    """Open (or create) a results database.

    Parameters
    ----------
    path : str or Path
        SQLite file.
    readonly : bool, optional
        Open an existing store for reading only (``results show``, ``export``, ``report``):
        a missing file is an error, never an empty new store.

    Raises
    ------
    ConfigError
        If the file is not a results store, has an older schema, does not exist (with
        `readonly`), or cannot be written (without it): checked here, before any fit runs.
    """

    def __init__(self, path: str | Path, *, readonly: bool = False) -> None:
        self.path = Path(path)
        self.readonly = readonly
        if readonly and not self.path.is_file():
            raise ConfigError(f'results store {self.path} does not exist; give the --store '
                              'that driver-sim identify wrote')
        try:
            if readonly:
                self._db = sqlite3.connect(f'{self.path.resolve().as_uri()}?mode=ro',
                                           uri=True, timeout=30.0)
            else:
                self._db = sqlite3.connect(self.path, timeout=30.0)
                self._db.execute(
                    'CREATE TABLE IF NOT EXISTS fits (id INTEGER PRIMARY KEY, '
                    + ', '.join(f'{c} {t}' for c, t in COLUMNS) + ')')
                self._db.execute('CREATE INDEX IF NOT EXISTS fits_model ON fits '
                                 '(model, delay_s)')
            have = {r[1] for r in self._db.execute('PRAGMA table_info(fits)')}
        except sqlite3.OperationalError as err:
            raise ConfigError(f'cannot open results store {self.path} ({err}); choose a '
                              'writable --store path') from err
        except sqlite3.DatabaseError as err:
            raise ConfigError(f'{self.path} is not a driver_sim results store ({err})') from err
        if not have:
            raise ConfigError(f'{self.path} is not a driver_sim results store (no fits table)')
        if not readonly:
            for c, t in COLUMNS:
                if c in ADDED_COLUMNS and c not in have:
                    try:
                        self._db.execute(f'ALTER TABLE fits ADD COLUMN {c} {t}')
                    except sqlite3.OperationalError as err:
                        if 'duplicate column' not in str(err):   # another identify added it
                            raise ConfigError(
                                f'results store {self.path} has an older schema and cannot '
                                f'be upgraded ({err}); fix its permissions or choose another '
                                '--store; nothing was fitted') from err
                    have.add(c)
        self._have = tuple(c for c in _NAMES if c in have)
        missing = [c for c in _NAMES if c not in have and c not in ADDED_COLUMNS]
        if missing:
            raise ConfigError(f'{self.path} has an older schema (missing {missing}); use a new '
                              'store file')
        if not readonly:
            self._check_writable()

    def _check_writable(self) -> None:
        """Write and roll back one row: a store that cannot take results fails now."""
        try:
            self._db.execute('BEGIN IMMEDIATE')
            self._db.execute('INSERT INTO fits (job_key) VALUES (?)', ('__write_probe__',))
        except sqlite3.OperationalError as err:
            raise ConfigError(f'results store {self.path} cannot be written ({err}); fix its '
                              'permissions or choose another --store; nothing was fitted') \
                from err
        finally:
            self._db.rollback()

    def done_keys(self) -> set[str]:
        """job_key of every row already stored (finished or failed)."""
        return {r[0] for r in self._db.execute('SELECT job_key FROM fits')}

    def add(self, rows: Iterable[dict[str, Any]]) -> int:
        """Insert rows (replacing a row with the same job_key); returns how many."""
        n = 0
        stamp = time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())
        with self._db:
            for row in rows:
                unknown = set(row) - set(_NAMES)
                if unknown:
                    raise ConfigError(f'unknown result column(s) {sorted(unknown)}')
                full = {c: row.get(c) for c in _NAMES}
                full['created_utc'] = full['created_utc'] or stamp
                self._db.execute(f'INSERT OR REPLACE INTO fits ({", ".join(_NAMES)}) '
                                 f'VALUES ({", ".join("?" * len(_NAMES))})',
                                 [full[c] for c in _NAMES])
                n += 1
        return n

    def rows(self, where: str = '', params: tuple[Any, ...] = ()) -> Iterator[dict[str, Any]]:
        """Rows as dicts with their ``id`` (optionally filtered by an SQL `where` clause with
        `params`)."""
        sql = f'SELECT id, {", ".join(self._have)} FROM fits' \
            + (f' WHERE {where}' if where else '') \
            + ' ORDER BY session, trial_index, model, delay_s, id'
        for r in self._db.execute(sql, params):
            yield {'id': r[0], **dict.fromkeys(_NAMES), **dict(zip(self._have, r[1:]))}

    def fit(self, fit_id: int) -> dict[str, Any]:
        """The row of fit `fit_id` (its ``id``: the first column of ``results show``).

        Raises
        ------
        ConfigError
            If the store has no such fit (the message says how to list them).
        """
        rows = list(self.rows('id = ?', (int(fit_id),)))
        if not rows:
            raise ConfigError(f'{self.path} has no fit {fit_id}; `driver-sim results show '
                              f'--store {self.path}` lists their ids')
        return rows[0]

    def export_csv(self, path: str | Path) -> int:
        """Write every row to a CSV file (one row per fit, with the truth, bias and
        correlation columns of the module docstring); returns the number of rows."""
        rows = [{**r, **_truth_columns(r)} for r in self.rows()]
        extra = [f'truth_{p}' for p in _PARAMETERS] + \
            [f'bias_{p}_percent' for p in _PARAMETERS] + ['corr_q_y_q_theta']
        with Path(path).open('w', newline='') as f:
            w = csv.DictWriter(f, fieldnames=['id', *_NAMES, *extra])
            w.writeheader()
            w.writerows(rows)
        return len(rows)

    def close(self) -> None:
        """Close the database."""
        self._db.close()


def _truth_columns(row: dict[str, Any]) -> dict[str, Any]:
    """truth_<p>, bias_<p>_percent (virtual drivers) and corr_q_y_q_theta of a row."""
    out: dict[str, Any] = {}
    truth = json.loads(row['truth_json']) if row.get('truth_json') else {}
    if truth.get('model') not in (None, row.get('model')):
        truth = {}                    # the driver is another model: no truth for this one
    for p in _PARAMETERS:
        t, v = truth.get(p), row.get(p)
        out[f'truth_{p}'] = t
        out[f'bias_{p}_percent'] = (100.0 * (v - t) / t if isinstance(t, (int, float)) and t
                                    and v is not None else None)
    cov = json.loads(row['covariance_json']) if row.get('covariance_json') else {}
    try:
        c = cov['q_y']['q_theta'] / (cov['q_y']['q_y'] * cov['q_theta']['q_theta']) ** 0.5
        out['corr_q_y_q_theta'] = c if c == c else None
    except (KeyError, TypeError, ZeroDivisionError, ValueError):
        out['corr_q_y_q_theta'] = None
    return out


def fit_row(result: Any, *, job_key: str, bag: dict[str, Any], delay_mode: str,
            noise_order: str, options: dict[str, Any], software: str) -> dict[str, Any]:
    """A store row of an identification's FitResult."""
    p, se = result.parameters, result.standard_errors
    return {
        'job_key': job_key, **bag, 'model': result.model, 'delay_s': result.delay_s,
        'delay_mode': delay_mode, 'noise_order': noise_order,
        'status': 'ok' if result.ok else 'flagged',
        'q_y': p.get('q_y'), 'q_theta': p.get('q_theta'), 'nms_freq_hz': p.get('nms_freq_hz'),
        'nms_damping': p.get('nms_damping'), 'se_q_y': se.get('q_y'),
        'se_q_theta': se.get('q_theta'), 'se_nms_freq_hz': se.get('nms_freq_hz'),
        'se_nms_damping': se.get('nms_damping'), 'xi_upsilon_deg': result.xi_upsilon_deg,
        'xi_eps_deg': result.xi_eps_deg, 'vaf_percent': result.vaf_percent,
        'ljung_box_pvalue': result.ljung_box_pvalue, 'iterations': result.iterations,
        'n_evals': result.n_evals, 'converged': int(bool(result.converged)),
        'wall_time_s': result.wall_time_s,
        'noise_ar_json': json.dumps([float(v) for v in result.noise_model.ar]),
        'noise_ma_json': json.dumps([float(v) for v in result.noise_model.ma]),
        'flags': ','.join(result.flags), 'message': result.message,
        'n_samples': result.n_samples, 'fixed_json': json.dumps(result.fixed),
        'options_json': json.dumps(options, default=str), 'software': software,
        'covariance_json': json.dumps(getattr(result, 'covariance', {}) or {}),
        'diagnostics_json': (json.dumps(result.diagnostics.to_dict())
                             if getattr(result, 'diagnostics', None) is not None else None),
    }
