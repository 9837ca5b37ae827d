<?xml version="1.0" encoding="utf-8"?>
<Grip version="1" name="lateral" title="lateral" category="two-step" taxonomy="lateral" object="fork" qr="2"/>
