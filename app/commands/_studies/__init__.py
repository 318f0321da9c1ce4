"""One module per ``recna study`` sub-study (see ``app.commands.study``)."""
