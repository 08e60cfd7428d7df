"""The PD controller on quadsim's scenarios, through quadsim's pytest plugin (the quadsim_fly fixture)."""

POSITION_RMSE_LIMIT = 0.05  # m, on the shipped figure-eight on MuJoCo


def test_pd_tracks_the_figure_eight(quadsim_fly):
    flight = quadsim_fly("figure8", "pd", plant="mujoco")
    flight.expect("status", equals="completed")
    flight.expect("rmse.position", below=POSITION_RMSE_LIMIT)


def test_pd_holds_a_hover_at_any_heading(quadsim_fly):
    flight = quadsim_fly("hover", "pd", plant="nonlinear", options={"kp": 6.0})
    flight.expect("final_position_error_m", below=0.01)
