<?xml version="1.0" encoding="utf-8"?>
<Grip version="1" name="chuck_closed" title="chuck closed (standard tripod closed)" category="two-step" taxonomy="tripod" object="crisps" qr="3"/>
