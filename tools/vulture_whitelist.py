"""Names that vulture (the dead-code finder .ci/run runs) cannot see used, each used by a framework or by users.

Checked with ``vulture quadsim controllers tests benchmarks docs examples tools tools/vulture_whitelist.py
--min-confidence 60``: a name listed here is referenced, which is all vulture needs. Add a name only with the
reason it is used from outside Python's view.
"""

# ruff: noqa: B018, F821
# pydantic reads these: the models' configuration and their validators, called by the model machinery
model_config
_._air_needs_aerodynamics
_._carried
_._complete
_._extras_are_tables
_._faults_in_the_flight
_._filled
_._known_parameters
_._known_solver
_._named
_._one_kind
_._times_increase
_._unique
_._intervals

# Python and its frameworks call these: the lazy module attributes (PEP 562), Gymnasium's spaces, pytest's hooks,
# the warnings module's showwarning (the command line's replacement for it)
__getattr__
__dir__
_.showwarning
_.action_space
_.observation_space
pytest_collection_modifyitems
pytest_configure
pytest_sessionfinish
exitstatus
_.exitstatus

# a cache key: quadsim.sim.world._compiled's version argument is read by functools.lru_cache alone
version

# set for the C libraries underneath: numpy's flags and MuJoCo's actuator dynamics type
_.writeable
_.dyntype

# public API for users: the MPC's disturbance estimate, and the example plugin's class (its entry point)
_.disturbance
PDController

# the designs' input maxima, read by name (BrysonWeights.limit, through SCALED_INPUTS) and set from scenario files
_.max_thrust
_.max_torque
_.max_yaw_torque

# pytest reads a test module's marks from this name (tests/export/test_export.py: skipped without a C compiler)
pytestmark

# the estimator contract's figures and calls for users' estimators (quadsim.estimators), and the tests' estimators
# flown by import path (tests/test_estimators.py)
_.noise_std
_.imu_latency
_.imu
gyro
Recorder
Stale
Short
ImuLog
FixesOnly
Gained
Documented
undocumented
NOT_A_FACTORY
OptionsNotAModel
ProvidesAString
ProvidesAnUnknownChannel
