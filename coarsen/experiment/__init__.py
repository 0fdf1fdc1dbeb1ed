"""The experiment: an impact's parameters in SI units (``physical``) and the model's
predictions for it in mm and ms (``prediction``)."""
