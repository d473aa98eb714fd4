    <root BTCPP_format="4">
      <BehaviorTree>
        <NodeWithIntPorts input="not_a_number" output="{result}"/>
      </BehaviorTree>
    </root>
  
