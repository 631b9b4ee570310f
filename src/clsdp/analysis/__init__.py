"""Why the policies act as they do: Integrated Gradients attribution of the action chunk to an
agent's camera (`attribution`), and the contextualizer prior's text-vs-image attention (`attention`).
Both run on trained runs and write a results folder with the command, config and commit."""
