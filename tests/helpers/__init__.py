"""Small builders shared by the model and training tests."""
