<?xml version="1.0" encoding="utf-8"?>
<Grip version="1" name="mouse" title="mouse" category="triple-step" taxonomy="" object="mouse" qr="5"/>
