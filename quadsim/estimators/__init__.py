"""The estimator contract: what stands between a flight's sensors and its controller, and what it hands on. It is
stated here and only here (docs/estimators.md shows this text); ``quadsim.sim.loop`` holds every estimator to it.

What an estimator is: an object with ``fix`` and ``estimate``. Subclass ``quadsim.estimators.base.Estimator`` and
implement them; ``reset`` and ``imu`` have defaults there. It is built once per flight, before take-off, by a
factory: a callable taking an ``EstimatorContext`` (the nominal vehicle, the control rate, each sensor channel's
rate, latency and noise, the IMU's figures, the controller's delay, and the estimator's validated options) and
returning the
estimator; a class whose ``__init__`` takes the context is such a factory. A factory may carry ``options`` (a
pydantic model or a dataclass, validated strictly like a controller's), ``summary`` and ``provides``, the channels
its estimate fills whatever the sensors provide (the EKF: all four, so a full-state design flies on position fixes
and an IMU; by default, the channels the sensors provide). The built-in estimators are
``quadsim.estimators.registry``'s, by name (``measured``, the default, ``predicted`` and ``ekf``); a plugin declares
its own in the entry-point group ``quadsim.estimators``, and any factory flies by import path (``mine.py:Filter``,
``pkg.mod:Filter``): ``[estimator] kind = "..."`` with its options beside it, or ``--estimator``; the API
(``quadsim.fly``, ``quadsim.compare``, ``quadsim.Simulator``) also takes the factory itself.

When it is called, in the order of a flight:

* ``reset(x0)`` once, before anything else, with the believed initial 12-state (the flight's start);
* ``imu(t, gyro, accel)`` with every IMU reading as it is delivered (``[sensors.imu]``): body rates (rad/s) and
  specific force (m/s^2), both (3,) in the body frame (x forward, y left, z up) at the vehicle's ``imu`` site,
  errors included; t (s) when it was taken. A flight without an IMU makes no such call, nor does one whose
  estimator has no ``imu`` (its fixes arrive all the same); readings that arrive at the same sample as a fix come
  first;
* ``fix(t, channel, value)`` with every reading of another channel as it is delivered: ``channel`` is one of
  ``quadsim.state.CHANNELS`` (``position``, ``velocity``, ``attitude``, ``rate``) and ``value`` (3,) its entries
  of the 12-state, in the state's units and order (m; m/s; ZYX Euler angles in rad; their rates in rad/s); t (s)
  when it was taken, so a late fix says how late it is. At t = 0 every channel's first reading is delivered at
  once; after that each one arrives ``latency`` after it was taken, at its own rate (one per control update
  without one). ``value`` is read-only, and valid only during the call (copy what is kept);
* ``estimate(j, t, pending)`` at every control update j (t = j / rate_hz, s), after that update's readings: the
  12-state handed to the controller as its ``y`` (any entry may be NaN for a channel nobody measures; the array
  is copied at once, so the estimator may reuse it). ``pending`` holds the recent commands, oldest first, as
  (t issued in s, the four rotor thrusts in N as the mixer clipped them): each takes effect ``delay`` after it
  was issued, and they reach back to the one in effect when the oldest reading still on its way was taken (what
  a predictor needs);
* ``covariance()``, optionally: the (12, 12) covariance of the last estimate's error.

An estimator sees only the readings and the derived models of ``quadsim.vehicle``, never the plant or MuJoCo. One
that raises ends the flight with an ``EstimatorError`` naming it, the update and the time.
"""
